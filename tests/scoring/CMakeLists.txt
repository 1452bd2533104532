ablate_add_test(ablate_scoring_tests
  SOURCES scoring_test.cpp scoring_exact_test.cpp
  LIBS ablate::engine
  LABELS scoring)

# Scoring speed on a full-size CT grid (512×512×300), reported as voxels per second.
if(ABLATE_BUILD_BENCHMARKS)
  find_package(benchmark CONFIG REQUIRED)
  add_executable(ablate_bench_scoring bench_scoring.cpp)
  target_include_directories(ablate_bench_scoring PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(ablate_bench_scoring PRIVATE ablate::engine ablate_defaults benchmark::benchmark)
endif()

# The score on real labels (TotalSegmentator's abdominal CT): ITK's NIfTI reader is used here
# directly, in the test only, so this test does not depend on engine/io.
enable_language(C)  # ITKConfig's HDF5 probe needs it (see engine/scoring/CMakeLists.txt)
find_package(ITK REQUIRED COMPONENTS ITKIOImageBase ITKIONIFTI)
ablate_add_test(ablate_scoring_data_tests
  SOURCES scoring_data_test.cpp
  LIBS ablate::engine ${ITK_LIBRARIES}
  LABELS scoring shared-data)
target_include_directories(ablate_scoring_data_tests SYSTEM PRIVATE ${ITK_INCLUDE_DIRS})
