ablate_add_test(ablate_render_tests
  SOURCES render_test.cpp cutaway_test.cpp classification_test.cpp slice_test.cpp slice_view_test.cpp images_test.cpp golden_test.cpp
  LIBS ablate::engine ablate::images
  LABELS render)
