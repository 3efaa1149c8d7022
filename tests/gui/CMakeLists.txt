vobj_add_test(test_view_model SOURCES test_view_model.cpp LIBS vobj::gui_model)
if(TARGET vobj::gui AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/test_viewer_window.cpp)
  vobj_add_test(test_viewer_window SOURCES test_viewer_window.cpp LIBS vobj::gui)
endif()
