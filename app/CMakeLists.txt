# The `ablate` command line (and, when GLFW is found, the viewer).
find_package(CLI11 CONFIG REQUIRED)
add_executable(ablate
  main.cpp
  cmd_demo.cpp
  cmd_render.cpp
)
target_link_libraries(ablate PRIVATE ablate::engine ablate::images ablate_defaults CLI11::CLI11)
