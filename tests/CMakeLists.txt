find_package(GTest CONFIG REQUIRED)
include(GoogleTest)

# ablate_add_test(NAME SOURCES... [LIBS ...] [LABELS ...])
function(ablate_add_test name)
  cmake_parse_arguments(T "" "" "SOURCES;LIBS;LABELS" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE ${T_LIBS} ablate_defaults GTest::gtest GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE ABLATE_SHARED_DIR="${ABLATE_SHARED_DIR}"
                                             ABLATE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS "${T_LABELS}")
endfunction()

add_subdirectory(engine)
if(ABLATE_BUILD_BENCHMARKS)
  add_subdirectory(bench)
endif()
