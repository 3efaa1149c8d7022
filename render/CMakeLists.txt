# vobj::render: scene model, scene files, reference and segmented raycasters. GLM + OpenMP only.
file(GLOB VOBJ_RENDER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(vobj_render ${VOBJ_RENDER_SOURCES})
add_library(vobj::render ALIAS vobj_render)
target_include_directories(vobj_render PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(vobj_render PUBLIC vobj::core PRIVATE nlohmann_json::nlohmann_json PNG::PNG vobj::warnings)
