add_library(vobj_core
  src/affine.cpp
  src/atomic_file.cpp
  src/error.cpp
  src/huge_buffer.cpp
  src/parallel.cpp
  src/reserved_pages.cpp
  src/volume.cpp
  src/voxel_ranges.cpp)
add_library(vobj::core ALIAS vobj_core)
target_include_directories(vobj_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(vobj_core PUBLIC glm::glm OpenMP::OpenMP_CXX PRIVATE vobj::warnings)
target_compile_definitions(vobj_core PUBLIC GLM_ENABLE_EXPERIMENTAL
                                            VOBJ_VERSION="${PROJECT_VERSION}")
