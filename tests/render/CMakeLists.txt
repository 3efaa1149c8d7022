# One executable per test_*.cpp, so suites written in parallel do not break each other's build.
file(GLOB VOBJ_RENDER_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
foreach(src ${VOBJ_RENDER_TESTS})
  get_filename_component(name ${src} NAME_WE)
  vobj_add_test(${name} SOURCES ${src} LIBS vobj::render)
endforeach()
# The segmented renderer's tests once more with the AVX2 kernels only (16 lanes as two vectors,
# and 8), so that on an AVX-512 machine the AVX2 kernels are compared with the scalar ones too.
add_test(NAME Segmented.AllTestsWithAvx2Only COMMAND test_segmented)
set_tests_properties(Segmented.AllTestsWithAvx2Only PROPERTIES ENVIRONMENT "VOBJ_SIMD=avx2;QT_QPA_PLATFORM=offscreen")
# The kernel bound with the AVX2 kernels (16 lanes as two vectors) on an AVX-512 machine too.
add_test(NAME KernelBound.AllTestsWithAvx2Only COMMAND test_kernel_bound)
set_tests_properties(KernelBound.AllTestsWithAvx2Only PROPERTIES ENVIRONMENT "VOBJ_SIMD=avx2")
