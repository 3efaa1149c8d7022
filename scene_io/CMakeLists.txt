# vobj::scene_io: scene files whose sources are files on disk, read through vobj::io. The one
# resolver of the command line and the viewer (render/ reads no image files itself).
add_library(vobj_scene_io src/file_resolver.cpp)
add_library(vobj::scene_io ALIAS vobj_scene_io)
target_include_directories(vobj_scene_io PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(vobj_scene_io PUBLIC vobj::render PRIVATE vobj::io vobj::warnings)
