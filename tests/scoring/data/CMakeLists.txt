# The score on real labels (TotalSegmentator's abdominal CT): ITK's NIfTI reader is used here
# directly, in the test only, so this test does not depend on engine/io.
enable_language(C)  # ITKConfig's HDF5 probe needs it (see engine/scoring/CMakeLists.txt)
find_package(ITK REQUIRED COMPONENTS ITKIOImageBase ITKIONIFTI)
ablate_add_test(ablate_scoring_data_tests
  SOURCES scoring_data_test.cpp
  LIBS ablate::engine ${ITK_LIBRARIES}
  LABELS scoring)
target_include_directories(ablate_scoring_data_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_include_directories(ablate_scoring_data_tests SYSTEM PRIVATE ${ITK_INCLUDE_DIRS})
# A second label through ablate_add_test's LABELS is lost in gtest_discover_tests (CMake 3.25
# splits the list), so this folder carries it: every test here reads ../shared.
set_property(DIRECTORY PROPERTY LABELS shared-data)
