# ablate::images — image files and comparison (OpenImageIO), beside the engine, never in it.
find_package(OpenImageIO CONFIG REQUIRED)
# Debian 12's libopenimageio-dev 2.4 exports /usr/include/opencv4 although OpenCV is optional
# and not a dependency of the -dev package; drop it so configuring works without OpenCV.
foreach(prop INTERFACE_INCLUDE_DIRECTORIES INTERFACE_SYSTEM_INCLUDE_DIRECTORIES)
  get_target_property(dirs OpenImageIO::OpenImageIO ${prop})
  if(dirs)
    list(FILTER dirs EXCLUDE REGEX "opencv")
    set_target_properties(OpenImageIO::OpenImageIO PROPERTIES ${prop} "${dirs}")
  endif()
endforeach()
add_library(ablate_images STATIC images.cpp)
add_library(ablate::images ALIAS ablate_images)
target_include_directories(ablate_images PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(ablate_images PUBLIC ablate::engine PRIVATE ablate_defaults OpenImageIO::OpenImageIO)
