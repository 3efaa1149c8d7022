# Scene files whose sources are real files, read through vobj::scene_io (DICOM, NIfTI).
vobj_add_test(test_scene_io SOURCES test_scene_io.cpp LIBS vobj::scene_io vobj::io nlohmann_json::nlohmann_json)
