# Debian's ITK 5.2 headers know only the compiler they were built with: itk_compiler_detection.h
# stops with "Unsupported compiler" under clang. For the fuzz build (clang, libFuzzer) a copy with
# a clang branch is generated here (every C++11/14 feature macro ITK asks for set: clang 14 has
# them all) and included first, so its include guard hides the original.
find_file(VOBJ_ITK_COMPILER_DETECTION itk_compiler_detection.h PATH_SUFFIXES ITK-5.2 ITK-5.3 ITK-5.4)
get_filename_component(_itk_dir "${VOBJ_ITK_COMPILER_DETECTION}" DIRECTORY)
set(VOBJ_ITK_GNU_INFO ${_itk_dir}/compilers/ITK_COMPILER_INFO_GNU_CXX.h)
if(NOT VOBJ_ITK_COMPILER_DETECTION OR NOT EXISTS ${VOBJ_ITK_GNU_INFO})
  message(FATAL_ERROR "ITK's itk_compiler_detection.h or compilers/ITK_COMPILER_INFO_GNU_CXX.h not found")
endif()
file(READ ${VOBJ_ITK_COMPILER_DETECTION} _detection)
file(READ ${VOBJ_ITK_GNU_INFO} _gnu)
string(REGEX MATCHALL "ITK_COMPILER_CXX_[A-Z0-9_]+" _features "${_gnu}")
list(REMOVE_DUPLICATES _features)
set(_defines "")
foreach(f ${_features})
  string(APPEND _defines "#    define ${f} 1\n")
endforeach()
set(_needle "#  else\n#    error Unsupported compiler\n#  endif")
string(FIND "${_detection}" "${_needle}" _at)
if(_at LESS 0)
  message(FATAL_ERROR "unexpected ${VOBJ_ITK_COMPILER_DETECTION}: no 'Unsupported compiler' branch")
endif()
string(REPLACE "${_needle}" "#  elif ITK_COMPILER_IS_Clang\n${_defines}${_needle}" _detection "${_detection}")
file(WRITE ${PROJECT_BINARY_DIR}/itk_clang/itk_compiler_detection.h "${_detection}")
target_compile_options(vobj_io PRIVATE
  "SHELL:-include ${PROJECT_BINARY_DIR}/itk_clang/itk_compiler_detection.h")
