find_package(benchmark CONFIG REQUIRED)
add_executable(ablate_bench_engine bench_engine.cpp)
target_link_libraries(ablate_bench_engine PRIVATE ablate::engine ablate_defaults benchmark::benchmark)
