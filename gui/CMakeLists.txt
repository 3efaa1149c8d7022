# vobj::gui_model: the Qt-free view-model (testable without a window).
add_library(vobj_gui_model src/view_model.cpp src/slice.cpp)
add_library(vobj::gui_model ALIAS vobj_gui_model)
target_include_directories(vobj_gui_model PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(vobj_gui_model PUBLIC vobj::render PRIVATE vobj::warnings)

# vobj::gui: Qt6 widgets bound to the view-model; vobj-viewer: the application.
find_package(Qt6 REQUIRED COMPONENTS Widgets Concurrent)
set(CMAKE_AUTOMOC ON)
add_library(vobj_gui qt/render_view.cpp qt/render_view.h qt/main_window.cpp qt/main_window.h
            qt/study_loader.cpp qt/study_loader.h qt/series_browser.cpp qt/series_browser.h
            qt/transfer_editor.cpp qt/transfer_editor.h qt/properties_panel.cpp qt/properties_panel.h
            qt/slice_view.cpp qt/slice_view.h qt/presentation_window.cpp qt/presentation_window.h)
add_library(vobj::gui ALIAS vobj_gui)
target_include_directories(vobj_gui PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/qt)
target_link_libraries(vobj_gui PUBLIC vobj::gui_model Qt6::Widgets Qt6::Concurrent PRIVATE vobj::io vobj::registration vobj::warnings)

if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/qt/viewer_main.cpp)
  add_executable(vobj-viewer qt/viewer_main.cpp)
  target_link_libraries(vobj-viewer PRIVATE vobj::gui vobj::warnings)
  if(TARGET vobj::scene_io)
    target_link_libraries(vobj-viewer PRIVATE vobj::scene_io)
    target_compile_definitions(vobj-viewer PRIVATE VOBJ_HAVE_SCENE_IO=1)
  endif()
  set_target_properties(vobj-viewer PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
endif()
