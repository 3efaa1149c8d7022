# vobj::registration: fixedFromMoving transforms between volumes. Never resamples: the result is
# a matrix for a V-Object's worldFromObject. (ITK-based rigid/affine optimisation will live in
# .cpp files here; today: the Frame-of-Reference shortcut and a moments initialiser.)
add_library(vobj_registration src/initial_alignment.cpp)
add_library(vobj::registration ALIAS vobj_registration)
target_include_directories(vobj_registration PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(vobj_registration PUBLIC vobj::core PRIVATE vobj::warnings)
