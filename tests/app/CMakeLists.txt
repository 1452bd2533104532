ablate_add_test(ablate_app_tests
  SOURCES scenario_test.cpp run_test.cpp calibration_test.cpp strict_input_test.cpp
          report_html_test.cpp output_set_test.cpp run_outputs_test.cpp bioheat_run_test.cpp
          needle_run_test.cpp bounds_test.cpp record_file_test.cpp
  LIBS ablate_app
  LABELS app)
add_dependencies(ablate_app_tests ablate)
target_compile_definitions(ablate_app_tests PRIVATE ABLATE_EXE="$<TARGET_FILE:ablate>")

# Privacy end to end: the DICOM fixture writer needs ITK/GDCM in the test itself.
find_package(ITK REQUIRED COMPONENTS ITKIOImageBase ITKGDCM ITKIOGDCM)
find_package(ZLIB REQUIRED)
# DCMTK only to strip the fixture's patient attributes and read the SEG's.
find_package(DCMTK REQUIRED CONFIG)
ablate_add_test(ablate_app_privacy_tests
  SOURCES privacy_test.cpp
  LIBS ablate_app ${ITK_LIBRARIES} ZLIB::ZLIB DCMTK::dcmdata
  LABELS app)
target_include_directories(ablate_app_privacy_tests SYSTEM PRIVATE ${ITK_INCLUDE_DIRS} ${DCMTK_INCLUDE_DIRS})

# ablation.seg.dcm from a run on the shared DICOM CT with its SEG as labels (DCMTK in the test
# only to read the written file's attributes).
ablate_add_test(ablate_app_seg_tests
  SOURCES seg_run_test.cpp
  LIBS ablate_app DCMTK::dcmdata
  LABELS "app;shared-data")
target_include_directories(ablate_app_seg_tests SYSTEM PRIVATE ${DCMTK_INCLUDE_DIRS})

# libFuzzer on the scenario loader (strict JSON reader + parseScenario), built with clang by
# the script and run beside the HID fuzz test. It links the project's static libraries, so not
# in the sanitize build (their g++ sanitizer runtime would clash with clang's).
find_program(ABLATE_CLANGXX clang++)
if(ABLATE_CLANGXX AND NOT ABLATE_SANITIZE)
  add_test(NAME app_fuzz_scenario
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/run_fuzz_scenario.sh ${PROJECT_SOURCE_DIR}
                   ${PROJECT_BINARY_DIR} 20)
  set_tests_properties(app_fuzz_scenario PROPERTIES LABELS "app;devices;fuzz" TIMEOUT 600)
else()
  message(STATUS "clang++ not found or a sanitize build: the scenario fuzz test is not registered")
endif()

# Each library scenario's physical result (one run per scenario per process: its own binary).
ablate_add_test(ablate_app_outcome_tests
  SOURCES outcome_test.cpp
  LIBS ablate_app
  LABELS app)

# Focus and context in `ablate run`'s frames (its own binary: it runs the default scenario).
ablate_add_test(ablate_app_cutaway_tests
  SOURCES cutaway_run_test.cpp
  LIBS ablate_app ablate::images
  LABELS app)

# A session whose device is `hid`, fed the shared Wacom capture (label shared-data).
ablate_add_test(ablate_app_hid_session_tests
  SOURCES hid_session_test.cpp
  LIBS ablate_app
  LABELS "app;shared-data")

# `ablate run` and `ablate record` with a live `hid` device: hidapi against a umockdev testbed
# that this binary plays (label umockdev, counted by .ci/check-labels). Registered with add_test
# because the binary runs under umockdev-wrapper; a filter matching nothing fails.
if(ABLATE_HAVE_UMOCKDEV)
  add_executable(app_umockdev_test hid_umockdev_test.cpp)
  target_include_directories(app_umockdev_test PRIVATE ${PROJECT_SOURCE_DIR}/tests/support)
  target_link_libraries(app_umockdev_test PRIVATE ablate_app PkgConfig::UMOCKDEV ablate_defaults
                                                  GTest::gtest GTest::gtest_main)
  target_compile_definitions(app_umockdev_test PRIVATE ABLATE_SHARED_DIR="${ABLATE_SHARED_DIR}"
                                                       ABLATE_EXE="$<TARGET_FILE:ablate>")
  add_dependencies(app_umockdev_test ablate)
  add_test(NAME app_umockdev_live_device
           COMMAND ${ABLATE_UMOCKDEV_WRAPPER} $<TARGET_FILE:app_umockdev_test> --gtest_filter=AppUnderUmockdev.*)
  set_tests_properties(app_umockdev_live_device PROPERTIES LABELS "app;devices;shared-data;umockdev"
                       TIMEOUT 300 ENVIRONMENT "ASAN_OPTIONS=verify_asan_link_order=0"
                       FAIL_REGULAR_EXPRESSION "Running 0 tests")
endif()
