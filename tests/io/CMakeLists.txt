find_package(ITK REQUIRED COMPONENTS ITKIOImageBase ITKGDCM ITKIOGDCM)
find_package(ZLIB REQUIRED)
find_package(nlohmann_json CONFIG REQUIRED)

# The DICOM fixtures are written with ITK/GDCM by the test itself (never shared data copies).
ablate_add_test(ablate_io_tests
  SOURCES io_test.cpp dicom_test.cpp phantom_lesion_test.cpp corrupt_input_test.cpp
  LIBS ablate::engine ${ITK_LIBRARIES} ZLIB::ZLIB
  LABELS io)
target_include_directories(ablate_io_tests SYSTEM PRIVATE ${ITK_INCLUDE_DIRS})

# DICOM SEG out and in; DCMTK only to inspect and alter the files the engine wrote.
find_package(DCMTK REQUIRED CONFIG)
ablate_add_test(ablate_io_seg_tests
  SOURCES dicom_seg_test.cpp
  LIBS ablate::engine ${ITK_LIBRARIES} DCMTK::dcmdata
  LABELS io)
target_include_directories(ablate_io_seg_tests SYSTEM PRIVATE ${ITK_INCLUDE_DIRS} ${DCMTK_INCLUDE_DIRS})

ablate_add_test(ablate_io_shared_tests
  SOURCES shared_ct_test.cpp
  LIBS ablate::engine
  LABELS io shared-data)

ablate_add_test(ablate_io_shared_seg_tests
  SOURCES shared_seg_test.cpp
  LIBS ablate::engine DCMTK::dcmdata
  LABELS io shared-data)
target_include_directories(ablate_io_shared_seg_tests SYSTEM PRIVATE ${DCMTK_INCLUDE_DIRS})

ablate_add_test(ablate_presets_tests
  SOURCES presets_test.cpp
  LIBS ablate::engine nlohmann_json::nlohmann_json
  LABELS io)

# Runs the `ablate` binary itself (phantom, plant, convert).
ablate_add_test(ablate_io_cli_tests
  SOURCES cli_test.cpp
  LIBS ablate::engine
  LABELS io)
target_compile_definitions(ablate_io_cli_tests PRIVATE ABLATE_EXE="$<TARGET_FILE:ablate>")
add_dependencies(ablate_io_cli_tests ablate)
