# One executable per test_*.cpp, so suites written in parallel do not break each other's build.
file(GLOB VOBJ_RENDER_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
# test_simd_target runs only with VOBJ_SIMD set (below).
list(REMOVE_ITEM VOBJ_RENDER_TESTS ${CMAKE_CURRENT_SOURCE_DIR}/test_simd_target.cpp)
foreach(src ${VOBJ_RENDER_TESTS})
  get_filename_component(name ${src} NAME_WE)
  # The numerical stress suite (test_stress_*.cpp) runs with every other test and carries the label
  # `stress` (ctest -L stress runs it alone).
  set(labels "")
  if(name MATCHES "^test_stress")
    set(labels stress)
  endif()
  vobj_add_test(${name} SOURCES ${src} LIBS vobj::render LABELS ${labels})
endforeach()
# The tests of the renderers and of the kernel bound once more per Highway target the packet
# kernels may take (VOBJ_SIMD: the named target or the best one below it that this CPU has;
# SegmentedRenderer::packetKernelName() says which ran) and with the scalar kernel alone, so
# every compiled target's images are compared with the scalar kernel's on a machine that has them all.
foreach(simd ${VOBJ_SIMD_TARGETS} 0)
  foreach(t test_segmented test_segmented_random test_reference test_visibility test_kernel_bound test_pre_integration)
    add_test(NAME ${t}.VOBJ_SIMD=${simd} COMMAND ${t})
    set_tests_properties(${t}.VOBJ_SIMD=${simd} PROPERTIES ENVIRONMENT "VOBJ_SIMD=${simd};QT_QPA_PLATFORM=offscreen")
  endforeach()
endforeach()
# Which target VOBJ_SIMD selects, checked against the CPU's targets as Highway detects them: on a
# CPU with AVX-512, VOBJ_SIMD=avx512 must run the AVX-512 kernels (and skips, saying so, elsewhere).
find_package(hwy REQUIRED)
add_executable(test_simd_target test_simd_target.cpp)
target_link_libraries(test_simd_target PRIVATE vobj::render hwy::hwy GTest::gtest GTest::gtest_main vobj::warnings)
target_include_directories(test_simd_target PRIVATE ${PROJECT_SOURCE_DIR}/tests/support)
string(REPLACE ";" "," simd_targets "${VOBJ_SIMD_TARGETS}")
target_compile_definitions(test_simd_target PRIVATE VOBJ_TEST_SIMD_TARGETS="${simd_targets}")
# A test whose CPU lacks what it checks skips, and ctest reports it as not run.
function(vobj_simd_target_test name simd tests)
  add_test(NAME test_simd_target.${name} COMMAND test_simd_target --gtest_filter=SimdTarget.${tests})
  set_tests_properties(test_simd_target.${name} PROPERTIES ENVIRONMENT "VOBJ_SIMD=${simd}"
    SKIP_REGULAR_EXPRESSION "\\[  SKIPPED \\]")
endfunction()
vobj_simd_target_test(VOBJ_SIMD=scalar scalar "Scalar*")
if(avx512 IN_LIST VOBJ_SIMD_TARGETS)
  vobj_simd_target_test(VOBJ_SIMD=avx512 avx512 "Avx512SelectsTheAvx512Target")
  vobj_simd_target_test(VOBJ_SIMD=avx512.fallback avx512 "Avx512WithoutAvx512FallsBackToTheBestTargetBelow")
endif()
if(avx2 IN_LIST VOBJ_SIMD_TARGETS)
  vobj_simd_target_test(VOBJ_SIMD=avx2 avx2 "Avx2*")
endif()
