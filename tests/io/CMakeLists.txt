# One executable per test_*.cpp, so suites written in parallel do not break each other's build.
file(GLOB VOBJ_IO_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
foreach(src ${VOBJ_IO_TESTS})
  get_filename_component(name ${src} NAME_WE)
  vobj_add_test(${name} SOURCES ${src} LIBS vobj::io nlohmann_json::nlohmann_json)
endforeach()
# The DICOM SEG tests edit valid files into broken ones with DCMTK.
find_package(DCMTK REQUIRED)
target_link_libraries(test_dicom_seg PRIVATE DCMTK::dcmdata)
target_include_directories(test_dicom_seg SYSTEM PRIVATE ${DCMTK_INCLUDE_DIRS})
