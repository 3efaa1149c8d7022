cmake_minimum_required(VERSION 3.25)
# C is required: Debian's ITK 5.2 probes HDF5 with a C compiler.
project(vobj VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(VOBJ_BUILD_TESTS "Build the GoogleTest suites" ON)
option(VOBJ_BUILD_BENCH "Build the benchmarks" ON)
option(VOBJ_BUILD_GUI "Build the Qt6 viewer" ON)
option(VOBJ_WARNINGS_AS_ERRORS "Treat warnings as errors" OFF)
option(VOBJ_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(VOBJ_FUZZ "Build the libFuzzer targets of tests/fuzz (clang; the fuzz preset)" OFF)
# The Highway targets the packet kernels are compiled for, besides the scalar baseline that
# Highway always builds (names as VOBJ_SIMD takes them). Sanitizer builds take none: GCC 12 needs
# over 15 minutes of CPU for the AVX2 target of render/src/kernels/packet_kernel.cpp alone under ASan (5 s
# for the baseline), which a 2-core CI run cannot afford. Their suite then runs the scalar kernels,
# which the release suite compares bit for bit with every compiled target's.
if(VOBJ_SANITIZE)
  set(VOBJ_SIMD_TARGETS_DEFAULT "")
else()
  set(VOBJ_SIMD_TARGETS_DEFAULT avx512 avx2 sse4)
endif()
set(VOBJ_SIMD_TARGETS "${VOBJ_SIMD_TARGETS_DEFAULT}" CACHE STRING
    "Highway targets of the packet kernels, a list of avx512, avx2, sse4")

find_program(VOBJ_CCACHE ccache)
if(VOBJ_CCACHE)
  set(CMAKE_C_COMPILER_LAUNCHER ${VOBJ_CCACHE})
  set(CMAKE_CXX_COMPILER_LAUNCHER ${VOBJ_CCACHE})
endif()

# Warnings live in one INTERFACE target that every project target links privately.
add_library(vobj_warnings INTERFACE)
add_library(vobj::warnings ALIAS vobj_warnings)
# -Wno-restrict: GCC 12 reports false overlaps inside std::string's operator+ at -O2 (GCC bug 105329).
target_compile_options(vobj_warnings INTERFACE -Wall -Wextra -Wpedantic $<$<CXX_COMPILER_ID:GNU>:-Wshadow=local> -Wnon-virtual-dtor
                                               $<$<CXX_COMPILER_ID:GNU>:-Wno-restrict>
                                               # GCC 12 with ASan reports std::regex/std::function
                                               # members as maybe-uninitialized (false positive).
                                               $<$<AND:$<CXX_COMPILER_ID:GNU>,$<BOOL:${VOBJ_SANITIZE}>>:-Wno-maybe-uninitialized>
                                               $<$<BOOL:${VOBJ_WARNINGS_AS_ERRORS}>:-Werror>)
if(VOBJ_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()
if(VOBJ_FUZZ)
  # Coverage instrumentation everywhere; only the fuzz targets link libFuzzer's main.
  add_compile_options(-fsanitize=fuzzer-no-link)
endif()

find_package(glm REQUIRED)
find_package(OpenMP REQUIRED COMPONENTS CXX)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(PNG REQUIRED)
find_package(Threads REQUIRED)

set(VOBJ_SHARED_DATA_DIR "${CMAKE_CURRENT_SOURCE_DIR}/../shared/data" CACHE PATH
    "Folder of real public studies (see ../shared/data/README.md); tests skip when absent")
set(VOBJ_SAMPLE_DATA_DIR "${CMAKE_CURRENT_SOURCE_DIR}/sample_data/out" CACHE PATH
    "Folder where sample_data/ gathers public files and writes phantoms")

# Library folders, bottom up. Each defines vobj::<folder> once it holds real code.
foreach(dir core io registration render scene_io)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()
if(VOBJ_BUILD_GUI AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/gui/CMakeLists.txt)
  add_subdirectory(gui)
endif()
if(VOBJ_FUZZ AND TARGET vobj_io AND CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  include(tests/fuzz/itk_clang.cmake)
endif()
foreach(dir apps sample_data)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()
if(VOBJ_BUILD_BENCH AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/bench/CMakeLists.txt)
  add_subdirectory(bench)
endif()
if(VOBJ_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
elseif(VOBJ_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
