# Numerical stability on hard cases (issue 7): drift, tiny pulses, thresholds, extremes, NaN/Inf.
ablate_add_test(ablate_stability_tests
  SOURCES stability_test.cpp
  LIBS ablate::engine
  LABELS stability)
# The engine tests' builders (homogeneous blocks, poses), shared rather than copied.
target_include_directories(ablate_stability_tests PRIVATE ${PROJECT_SOURCE_DIR}/tests/engine)
