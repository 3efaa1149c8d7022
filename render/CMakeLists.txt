# vobj::render: scene model, scene files, reference and segmented raycasters. GLM + OpenMP only.
file(GLOB_RECURSE VOBJ_RENDER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(vobj_render ${VOBJ_RENDER_SOURCES})
add_library(vobj::render ALIAS vobj_render)
target_include_directories(vobj_render PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
# src/: foreach_target.h includes the per-target sources by their names.
target_include_directories(vobj_render PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
find_package(hwy REQUIRED)
target_link_libraries(vobj_render PUBLIC vobj::core PRIVATE nlohmann_json::nlohmann_json PNG::PNG hwy::hwy vobj::warnings)
# The packet kernels (Highway, compiled per target) repeat the scalar kernels' float operations
# bit for bit: no fused multiply-adds (Highway's AVX2 and AVX-512 targets have FMA), whatever the
# build's flags.
# Targets left out: SSSE3 (SSE4 covers the same CPUs but a few, and each target costs compile
# time) and the scalable-vector ones (SVE, RVV: the kernels size their lane state at compile time).
# Targets not in VOBJ_SIMD_TARGETS are left out too.
set(vobj_hwy_disabled "HWY_SSSE3|HWY_SVE|HWY_SVE2|HWY_SVE_256|HWY_SVE2_128|HWY_RVV")
set(hwy_names_avx512 "HWY_AVX3|HWY_AVX3_DL")
set(hwy_names_avx2 "HWY_AVX2")
set(hwy_names_sse4 "HWY_SSE4")
foreach(simd avx512 avx2 sse4)
  if(NOT simd IN_LIST VOBJ_SIMD_TARGETS)
    string(APPEND vobj_hwy_disabled "|${hwy_names_${simd}}")
  endif()
endforeach()
foreach(simd ${VOBJ_SIMD_TARGETS})
  if(NOT simd MATCHES "^(avx512|avx2|sse4)$")
    message(FATAL_ERROR "VOBJ_SIMD_TARGETS: '${simd}' is not one of avx512, avx2, sse4")
  endif()
endforeach()
set_source_files_properties(src/kernels/packet_kernel.cpp src/kernels/kernel_bound_packet.cpp PROPERTIES COMPILE_DEFINITIONS
  "HWY_DISABLED_TARGETS=(${vobj_hwy_disabled})")
set_source_files_properties(src/kernels/packet_kernel.cpp src/kernels/kernel_bound_packet.cpp PROPERTIES COMPILE_OPTIONS "-ffp-contract=off")
# The fuzz targets parse scene and registration files and never run a packet kernel, whose two
# Highway files clang 14 does not finish compiling in an hour with ASan + UBSan at -O2: in the
# fuzz build they are compiled at -O1 without the sanitizers. Everything a fuzzer reaches keeps them.
if(VOBJ_FUZZ)
  set_source_files_properties(src/kernels/packet_kernel.cpp src/kernels/kernel_bound_packet.cpp PROPERTIES COMPILE_OPTIONS
    "-ffp-contract=off;-O1;-fno-sanitize=address,undefined")
endif()
