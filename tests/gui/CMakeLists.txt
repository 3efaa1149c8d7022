vobj_add_test(test_view_model SOURCES test_view_model.cpp test_view_model_edits.cpp test_presets.cpp LIBS vobj::gui_model)
if(TARGET vobj::gui AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/test_viewer_window.cpp)
  vobj_add_test(test_viewer_window SOURCES test_viewer_window.cpp LIBS vobj::gui)
endif()
if(TARGET vobj-viewer)
  # The application itself, offscreen: renders a screenshot and exits 0; a bad scene exits non-zero.
  add_test(NAME Viewer.ScreenshotOffscreen
           COMMAND $<TARGET_FILE:vobj-viewer> --size 160x120 --screenshot ${CMAKE_CURRENT_BINARY_DIR}/viewer_shot.png)
  add_test(NAME Viewer.BadSceneExitsNonZero COMMAND $<TARGET_FILE:vobj-viewer> /nonexistent/scene.json --screenshot x.png)
  set_tests_properties(Viewer.BadSceneExitsNonZero PROPERTIES WILL_FAIL TRUE)
  set_tests_properties(Viewer.ScreenshotOffscreen Viewer.BadSceneExitsNonZero PROPERTIES ENVIRONMENT QT_QPA_PLATFORM=offscreen)
endif()
vobj_add_test(test_validation SOURCES test_validation.cpp LIBS vobj::gui_model)
if(TARGET vobj-viewer AND TARGET vobj)
  # Runs both programs: they must be built first.
  vobj_add_test(test_viewer_screenshot SOURCES test_viewer_screenshot.cpp LIBS vobj::render)
  add_dependencies(test_viewer_screenshot vobj vobj-viewer)
endif()
