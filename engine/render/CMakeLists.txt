# The CPU renderer and slice views: sources of ablate_engine (no image files here).
target_sources(ablate_engine PRIVATE
  ${CMAKE_CURRENT_SOURCE_DIR}/transfer.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/classification.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/derived.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/renderer.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/ray_march.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/slice.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/slice_view.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/margin_map.cpp
)

# ablate::images — PNG/EXR output and image comparison through OpenImageIO, kept out of the
# engine so that only what writes or compares images links it.
add_subdirectory(imageio)
