find_package(GTest CONFIG REQUIRED)
include(GoogleTest)

# ablate_add_test(NAME SOURCES... [LIBS ...] [LABELS ...] [EMULATOR command...] [LOCK resource])
# EMULATOR wraps discovery and every run (the viewer tests: xvfb-run -a ...). LOCK: tests of
# one resource never run at the same time (xvfb-run -a picks its display racily).
# Tests that read ../shared/ carry the label `shared-data` and use tests/support/shared_data.hpp.
function(ablate_add_test name)
  cmake_parse_arguments(T "" "LOCK" "SOURCES;LIBS;LABELS;EMULATOR" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR}/tests/support)
  target_link_libraries(${name} PRIVATE ${T_LIBS} ablate_defaults GTest::gtest GTest::gmock GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE ABLATE_SHARED_DIR="${ABLATE_SHARED_DIR}"
                                             ABLATE_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                             ABLATE_BINARY_DIR="${PROJECT_BINARY_DIR}")
  if(T_EMULATOR)
    set_property(TARGET ${name} PROPERTY CROSSCOMPILING_EMULATOR ${T_EMULATOR})
  endif()
  # Labels are set after discovery: gtest_discover_tests' PROPERTIES splits a list value.
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 120 TEST_LIST ${name}_TESTS)
  if(T_LABELS OR T_LOCK)
    set(props "")
    if(T_LABELS)
      string(APPEND props " LABELS \"${T_LABELS}\"")
    endif()
    if(T_LOCK)
      string(APPEND props " RESOURCE_LOCK ${T_LOCK}")
    endif()
    set(script ${CMAKE_CURRENT_BINARY_DIR}/${name}_labels.cmake)
    file(WRITE ${script} "if(${name}_TESTS)\n  set_tests_properties(\${${name}_TESTS} PROPERTIES${props})\nendif()\n")
    set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES ${script})
  endif()
endfunction()

# umockdev (the hidapi path without hardware), found once for the devices and app tests that run
# under umockdev-wrapper: ABLATE_HAVE_UMOCKDEV says whether they register.
set(ABLATE_HAVE_UMOCKDEV OFF)
find_package(PkgConfig)
if(ABLATE_HAVE_HIDAPI AND PKG_CONFIG_FOUND)
  pkg_check_modules(UMOCKDEV IMPORTED_TARGET umockdev-1.0)
  find_program(ABLATE_UMOCKDEV_WRAPPER umockdev-wrapper)
  if(UMOCKDEV_FOUND AND ABLATE_UMOCKDEV_WRAPPER)
    set(ABLATE_HAVE_UMOCKDEV ON)
  endif()
endif()

foreach(part engine io scoring render devices app stability study viewer)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${part}/CMakeLists.txt)
    add_subdirectory(${part})
  endif()
endforeach()
if(ABLATE_BUILD_BENCHMARKS)
  add_subdirectory(bench)
endif()
