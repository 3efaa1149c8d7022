# One executable per test_*.cpp, so suites written in parallel do not break each other's build.
file(GLOB VOBJ_RENDER_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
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
