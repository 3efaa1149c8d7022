find_package(GTest REQUIRED)
include(GoogleTest)

# vobj_add_test(NAME SOURCES... LIBS ...): one GoogleTest executable, its tests registered in CTest.
# Tests get VOBJ_SHARED_DATA_DIR / VOBJ_SAMPLE_DATA_DIR through the environment; a test that needs
# a folder that is absent calls GTEST_SKIP() with a message.
function(vobj_add_test name)
  cmake_parse_arguments(T "" "" "SOURCES;LIBS;LABELS" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE ${T_LIBS} GTest::gtest GTest::gtest_main GTest::gmock vobj::warnings)
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_FUNCTION_LIST_DIR}/support)
  # Data folders are compiled in (tests/support/test_data.h; environment variables override):
  # gtest_discover_tests passes only one ENVIRONMENT entry through its PROPERTIES.
  target_compile_definitions(${name} PRIVATE
    VOBJ_TEST_SHARED_DATA_DIR="${VOBJ_SHARED_DATA_DIR}"
    VOBJ_TEST_SAMPLE_DATA_DIR="${VOBJ_SAMPLE_DATA_DIR}"
    VOBJ_TEST_BINARY_DIR="${PROJECT_BINARY_DIR}"
    VOBJ_TEST_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  if(T_LABELS)
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES ENVIRONMENT "QT_QPA_PLATFORM=offscreen" LABELS "${T_LABELS}")
  else()
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES ENVIRONMENT "QT_QPA_PLATFORM=offscreen")
  endif()
endfunction()

foreach(dir core io registration render scene_io gui apps regression fuzz)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()

add_test(NAME Layering.NoToolkitHeadersInCoreOrRender COMMAND ${PROJECT_SOURCE_DIR}/scripts/check-layering)
