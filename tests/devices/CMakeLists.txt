# Devices layer tests (label `devices`; those reading ../shared/data/hid also `shared-data`).
ablate_add_test(devices_descriptor_test SOURCES descriptor_test.cpp LIBS ablate::devices LABELS devices)
ablate_add_test(devices_tool_test SOURCES tool_test.cpp reconnect_test.cpp LIBS ablate::devices LABELS devices)
ablate_add_test(devices_input_test SOURCES input_files_test.cpp LIBS ablate::devices LABELS devices)
ablate_add_test(devices_mapping_test SOURCES mapping_test.cpp LIBS ablate::devices LABELS devices)
ablate_add_test(devices_fixture_test SOURCES fixture_test.cpp LIBS ablate::devices LABELS "devices;shared-data")

# The command line as a user runs it (the headless command is the integration harness).
set(hid_dir ${ABLATE_SHARED_DIR}/data/hid)
add_test(NAME devices_cli_explain_spacenavigator
         COMMAND ablate devices --descriptor ${hid_dir}/3dconnexion_spacenavigator_046d_c626/descriptor.hex)
set_tests_properties(devices_cli_explain_spacenavigator PROPERTIES LABELS "devices;shared-data"
  PASS_REGULAR_EXPRESSION "role: 6-DOF.*input report 2 bits 0\\+3x16: variable relative logical -350..350")
add_test(NAME devices_cli_decode_wacom COMMAND ablate devices --reports ${hid_dir}/wacom_pen_tablet_056a_0081/recording.hid)
set_tests_properties(devices_cli_decode_wacom PROPERTIES LABELS "devices;shared-data"
  PASS_REGULAR_EXPRESSION "\"usage\":\"Digitizer/Tip Switch\",\"value\":1"
  FAIL_REGULAR_EXPRESSION "\"error\"")
add_test(NAME devices_cli_bad_descriptor COMMAND ablate devices --descriptor ${CMAKE_CURRENT_SOURCE_DIR}/CMakeLists.txt)
set_tests_properties(devices_cli_bad_descriptor PROPERTIES LABELS devices
  PASS_REGULAR_EXPRESSION "ablate: .*CMakeLists.txt: byte 0: ")

# libFuzzer on the descriptor parser and report decoder, built with clang by the script.
find_program(ABLATE_CLANGXX clang++)
if(ABLATE_CLANGXX)
  add_test(NAME devices_fuzz_hid
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/run_fuzz.sh ${PROJECT_SOURCE_DIR} ${PROJECT_BINARY_DIR}
                   ${ABLATE_SHARED_DIR} 20)
  set_tests_properties(devices_fuzz_hid PROPERTIES LABELS "devices;fuzz" TIMEOUT 300)
else()
  message(WARNING "clang++ not found: the HID fuzz test is not registered")
endif()

# hidapi itself against a umockdev testbed; the binary runs under umockdev-wrapper (its
# LD_PRELOAD fakes /sys and /dev), so it is registered with add_test rather than discovery.
if(ABLATE_HAVE_UMOCKDEV)
  add_executable(devices_umockdev_test umockdev_test.cpp)
  target_include_directories(devices_umockdev_test PRIVATE ${PROJECT_SOURCE_DIR}/tests/support)
  target_link_libraries(devices_umockdev_test PRIVATE ablate::devices PkgConfig::UMOCKDEV ablate_defaults
                                                      GTest::gtest GTest::gtest_main)
  target_compile_definitions(devices_umockdev_test PRIVATE ABLATE_SHARED_DIR="${ABLATE_SHARED_DIR}")
  # One ctest test per family (labels `umockdev`, `hotplug`), so .ci/run can count them
  # (tests/expected-labels.txt). A filter matching nothing would pass: "Running 0 tests" fails it.
  function(ablate_umockdev_test tname filter family)
    add_test(NAME ${tname} COMMAND ${ABLATE_UMOCKDEV_WRAPPER} $<TARGET_FILE:devices_umockdev_test>
                                   --gtest_filter=${filter})
    # The preload library comes before the sanitizer runtime; ASan must be told that is fine.
    set_tests_properties(${tname} PROPERTIES LABELS "devices;shared-data;${family}" TIMEOUT 120
                         ENVIRONMENT "ASAN_OPTIONS=verify_asan_link_order=0"
                         FAIL_REGULAR_EXPRESSION "Running 0 tests")
  endfunction()
  ablate_umockdev_test(devices_umockdev_hidapi "HidapiUnderUmockdev.*" umockdev)
  if(ABLATE_HAVE_LIBUSB)
    ablate_umockdev_test(devices_umockdev_hotplug "LibusbUnderUmockdev.*" hotplug)
  endif()
else()
  message(STATUS "umockdev not found: the hidapi end-to-end test is not built")
endif()
