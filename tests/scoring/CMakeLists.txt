ablate_add_test(ablate_scoring_tests
  SOURCES scoring_test.cpp scoring_exact_test.cpp margin_map_test.cpp
  LIBS ablate::engine
  LABELS scoring)

# Scoring speed on a full-size CT grid (512×512×300), reported as voxels per second.
if(ABLATE_BUILD_BENCHMARKS)
  find_package(benchmark CONFIG REQUIRED)
  add_executable(ablate_bench_scoring bench_scoring.cpp)
  target_include_directories(ablate_bench_scoring PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(ablate_bench_scoring PRIVATE ablate::engine ablate_defaults benchmark::benchmark)
endif()

# The score on real labels, in its own folder so that the folder's label marks it shared-data.
add_subdirectory(data)
