# Scoring: masks, margins and distances. ITK (distance maps only) stays private: its include
# folders sit on this object library alone, and the objects go into ablate_engine.
# ITKConfig loads every installed module, and Debian's ITKHDF5 probes HDF5 with a C compiler.
enable_language(C)
find_package(ITK REQUIRED COMPONENTS ITKDistanceMap ITKCommon)

add_library(ablate_scoring OBJECT score.cpp distance_map.cpp)
target_include_directories(ablate_scoring PRIVATE ${PROJECT_SOURCE_DIR}/engine/include)
target_include_directories(ablate_scoring SYSTEM PRIVATE ${ITK_INCLUDE_DIRS})
# ITK 5.2's neighbourhood iterators offset a null pointer (itkConstNeighborhoodIterator.hxx:705),
# which UBSan's pointer-overflow check aborts on; that check alone is off for these objects.
add_library(ablate_scoring_itk_flags INTERFACE)
if(ABLATE_SANITIZE)
  target_compile_options(ablate_scoring_itk_flags INTERFACE -fno-sanitize=pointer-overflow)
endif()
target_link_libraries(ablate_scoring PRIVATE glm::glm ablate_tool_state ablate_error ablate_defaults
                                             ablate_scoring_itk_flags)

target_sources(ablate_engine PRIVATE $<TARGET_OBJECTS:ablate_scoring>)
target_link_libraries(ablate_engine PRIVATE ${ITK_LIBRARIES})
