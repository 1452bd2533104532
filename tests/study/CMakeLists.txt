# The speed-against-error study (`ablate bench`, issue 7): exact-case helpers, Pareto front,
# output files, and the reduced study itself as run in CI.
ablate_add_test(ablate_study_tests
  SOURCES study_test.cpp
  LIBS ablate_app
  LABELS bench)
add_test(NAME ablate_bench_quick
         COMMAND ablate bench --quick --out ${CMAKE_CURRENT_BINARY_DIR}/bench-quick)
set_tests_properties(ablate_bench_quick PROPERTIES LABELS bench TIMEOUT 900)  # ~25 s; ~4 min under ASan
