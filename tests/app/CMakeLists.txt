ablate_add_test(ablate_app_tests
  SOURCES scenario_test.cpp run_test.cpp calibration_test.cpp bioheat_run_test.cpp
  LIBS ablate_app
  LABELS app)
add_dependencies(ablate_app_tests ablate)
target_compile_definitions(ablate_app_tests PRIVATE ABLATE_EXE="$<TARGET_FILE:ablate>")

# Privacy end to end: the DICOM fixture writer needs ITK/GDCM in the test itself.
find_package(ITK REQUIRED COMPONENTS ITKIOImageBase ITKGDCM ITKIOGDCM)
find_package(ZLIB REQUIRED)
ablate_add_test(ablate_app_privacy_tests
  SOURCES privacy_test.cpp
  LIBS ablate_app ${ITK_LIBRARIES} ZLIB::ZLIB
  LABELS app)
target_include_directories(ablate_app_privacy_tests SYSTEM PRIVATE ${ITK_INCLUDE_DIRS})
