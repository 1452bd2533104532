# ablate::images — image files and comparison (OpenImageIO), beside the engine, never in it.
include(AblateOpenImageIO)
ablate_find_openimageio()
add_library(ablate_images STATIC images.cpp)
add_library(ablate::images ALIAS ablate_images)
target_include_directories(ablate_images PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(ablate_images PUBLIC ablate::engine PRIVATE ablate_defaults OpenImageIO::OpenImageIO)
