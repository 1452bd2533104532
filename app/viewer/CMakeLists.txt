# The interactive viewer (ablate_viewer): GLFW window, OpenGL 4.3 core, Dear ImGui. Only app/
# links it; ablate_app (the `ablate run` path) and the engine know nothing of it.
# Sets ABLATE_VIEWER_FOUND in the parent scope.
set(ABLATE_VIEWER_FOUND OFF PARENT_SCOPE)
find_package(glfw3 3.3 CONFIG QUIET)
find_package(OpenGL QUIET)
find_package(PkgConfig QUIET)
if(PkgConfig_FOUND)
  pkg_check_modules(IMGUI QUIET IMPORTED_TARGET imgui)
endif()
if(NOT glfw3_FOUND OR NOT OpenGL_FOUND OR NOT IMGUI_FOUND)
  message(STATUS "ablate view: off (GLFW ${glfw3_FOUND}, OpenGL ${OpenGL_FOUND}, imgui ${IMGUI_FOUND})")
  return()
endif()

# Debian's libimgui-dev ships the GLFW and OpenGL 3 backends as examples, not in the library.
set(backends_dir /usr/share/doc/libimgui-dev/examples/backends)
set(backend_sources)
foreach(b imgui_impl_glfw imgui_impl_opengl3)
  if(EXISTS ${backends_dir}/${b}.cpp)
    list(APPEND backend_sources ${backends_dir}/${b}.cpp)
  elseif(EXISTS ${backends_dir}/${b}.cpp.gz)
    # Debian compresses large example files; unpack into the build tree.
    execute_process(COMMAND gzip -dc ${backends_dir}/${b}.cpp.gz
                    OUTPUT_FILE ${CMAKE_CURRENT_BINARY_DIR}/${b}.cpp RESULT_VARIABLE rc)
    if(NOT rc EQUAL 0)
      message(STATUS "ablate view: off (cannot unpack ${b}.cpp.gz)")
      return()
    endif()
    list(APPEND backend_sources ${CMAKE_CURRENT_BINARY_DIR}/${b}.cpp)
  else()
    message(STATUS "ablate view: off (${backends_dir}/${b}.cpp missing)")
    return()
  endif()
endforeach()

find_path(IMGUI_BACKENDS_INCLUDE imgui_impl_glfw.h PATHS ${IMGUI_INCLUDE_DIRS} PATH_SUFFIXES backends NO_DEFAULT_PATH)
if(NOT IMGUI_BACKENDS_INCLUDE)
  message(STATUS "ablate view: off (imgui backends headers not found)")
  return()
endif()

# The OpenGL 3 backend calls GL through the same prototypes as the viewer (gl.hpp, libGL)
# instead of its bundled gl3w loader, whose proc table indexing trips UBSan.
list(FILTER backend_sources INCLUDE REGEX "imgui_impl_(glfw|opengl3)")
foreach(src ${backend_sources})
  if(src MATCHES "imgui_impl_opengl3")
    set_source_files_properties(${src} PROPERTIES
      COMPILE_DEFINITIONS IMGUI_IMPL_OPENGL_LOADER_CUSTOM
      COMPILE_OPTIONS "-include;${CMAKE_CURRENT_SOURCE_DIR}/gl.hpp")
  endif()
endforeach()

# Third-party code: compiled without the project's warnings (sanitizer still applies).
add_library(ablate_imgui_backends STATIC ${backend_sources})
target_include_directories(ablate_imgui_backends SYSTEM PUBLIC ${IMGUI_BACKENDS_INCLUDE})
target_link_libraries(ablate_imgui_backends PUBLIC PkgConfig::IMGUI glfw OpenGL::GL PRIVATE ablate_sanitize ${CMAKE_DL_LIBS})

add_library(ablate_viewer STATIC
  live_session.cpp
  gpu_raycaster.cpp
  viewer.cpp
  viewer_ui.cpp
)
target_include_directories(ablate_viewer PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(ablate_viewer
  PUBLIC ablate_app
  PRIVATE ablate_defaults ablate_imgui_backends glfw OpenGL::GL)
find_package(Threads REQUIRED)
target_link_libraries(ablate_viewer PUBLIC Threads::Threads)
set(ABLATE_VIEWER_FOUND ON PARENT_SCOPE)
