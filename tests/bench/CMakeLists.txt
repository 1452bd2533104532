find_package(benchmark CONFIG REQUIRED)
add_executable(ablate_bench_engine bench_engine.cpp)
target_link_libraries(ablate_bench_engine PRIVATE ablate::engine ablate_defaults benchmark::benchmark)
# The README's deposition ratios, each pair of configurations run alternately in one process.
add_executable(ablate_bench_engine_pairs bench_engine_pairs.cpp)
target_link_libraries(ablate_bench_engine_pairs PRIVATE ablate::engine ablate_defaults)

# Renderer speed (counters frames_per_s). The real head CT case needs medical IO
# (ablate::io::readCt); until that lands the synthetic 256×256×108 case stands in for it.
add_executable(ablate_bench_render bench_render.cpp)
if(EXISTS ${PROJECT_SOURCE_DIR}/engine/include/ablate/io.hpp)
  target_sources(ablate_bench_render PRIVATE bench_render_headct.cpp)
endif()
target_compile_definitions(ablate_bench_render PRIVATE ABLATE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_link_libraries(ablate_bench_render PRIVATE ablate::engine ablate_defaults benchmark::benchmark)

# The viewer's GPU ray caster (needs a display: xvfb-run -a ablate_bench_viewer).
if(TARGET ablate_viewer)
  find_package(glfw3 3.3 CONFIG REQUIRED)
  find_package(OpenGL REQUIRED)
  add_executable(ablate_bench_viewer bench_viewer.cpp)
  target_compile_definitions(ablate_bench_viewer PRIVATE ABLATE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  target_link_libraries(ablate_bench_viewer PRIVATE ablate_viewer ablate_defaults glfw OpenGL::GL)
endif()
