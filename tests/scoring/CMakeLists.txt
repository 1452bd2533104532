ablate_add_test(ablate_scoring_tests
  SOURCES scoring_test.cpp scoring_exact_test.cpp
  LIBS ablate::engine
  LABELS scoring)
