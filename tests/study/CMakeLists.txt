# The speed-against-error study (`ablate bench`, issue 7): exact-case helpers, Pareto front,
# output files, and the reduced study itself as run in CI.
ablate_add_test(ablate_study_tests
  SOURCES study_test.cpp
  LIBS ablate_app
  LABELS bench)
# The quick study; its stdout is kept beside its files for the output test below.
set(ABLATE_BENCH_QUICK_DIR ${CMAKE_CURRENT_BINARY_DIR}/bench-quick)
add_test(NAME ablate_bench_quick
         COMMAND bash -c "set -o pipefail; mkdir -p '${ABLATE_BENCH_QUICK_DIR}' && \"$0\" bench --quick --out '${ABLATE_BENCH_QUICK_DIR}' | tee '${ABLATE_BENCH_QUICK_DIR}/stdout.txt'"
                 $<TARGET_FILE:ablate>)
set_tests_properties(ablate_bench_quick PROPERTIES LABELS bench TIMEOUT 900  # ~25 s; ~4 min under ASan
                     FIXTURES_SETUP bench_quick_outputs)
# What the quick study wrote and printed, checked against a front and knee recomputed from its CSV.
add_executable(ablate_study_output_test study_output_test.cpp)
target_link_libraries(ablate_study_output_test PRIVATE ablate_defaults GTest::gtest)
add_test(NAME StudyOutput.FrontAndKneeInCsvStdoutAndMarkdownAgreeWithARecomputation
         COMMAND ablate_study_output_test ${ABLATE_BENCH_QUICK_DIR})
set_tests_properties(StudyOutput.FrontAndKneeInCsvStdoutAndMarkdownAgreeWithARecomputation
                     PROPERTIES LABELS bench FIXTURES_REQUIRED bench_quick_outputs)
