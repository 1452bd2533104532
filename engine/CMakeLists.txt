# ablate::engine — volumes, tissues, beams, deposition, CPU rendering, medical IO, scoring.
# Links GLM publicly; ITK only privately, inside the IO and scoring object libraries.
find_package(glm CONFIG REQUIRED)
find_package(OpenMP REQUIRED)

add_library(ablate_engine STATIC
  src/grid.cpp
  src/tissue.cpp
  src/beam.cpp
  src/deposition.cpp
)
add_library(ablate::engine ALIAS ablate_engine)
target_include_directories(ablate_engine PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(ablate_engine
  PUBLIC glm::glm
  PRIVATE ablate_defaults OpenMP::OpenMP_CXX)
target_compile_definitions(ablate_engine PUBLIC $<$<CONFIG:Debug>:ABLATE_CHECK_STATE_EVERY_STEP=1>)
