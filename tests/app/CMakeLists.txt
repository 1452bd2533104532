ablate_add_test(ablate_app_tests
  SOURCES scenario_test.cpp run_test.cpp
  LIBS ablate_app
  LABELS app)
add_dependencies(ablate_app_tests ablate)
target_compile_definitions(ablate_app_tests PRIVATE ABLATE_EXE="$<TARGET_FILE:ablate>")
