# vobj::io: DICOM (images and SEG segmentations) through DCMTK, JPEG 2000 through OpenJPEG, NIfTI through
# nifticlib, threshold regions
# (connected components) through ITK. ITK headers stay in .cpp files.
find_package(DCMTK REQUIRED)
# DICOM Segmentation objects (src/dicom_seg*.cpp) through DCMTK's dcmseg, with its functional groups
# (dcmfg) and IOD modules (dcmiod); Debian's libdcmtk-dev ships them with the rest.
foreach(module dcmseg dcmfg dcmiod)
  if(NOT TARGET DCMTK::${module})
    message(FATAL_ERROR "DCMTK was found without its ${module} module (needed for DICOM SEG)")
  endif()
endforeach()
# No ITKIONIFTI: its libITKniftiio exports nifticlib's symbol names with NIfTI-1-only structs and
# would clash with libnifti2 in the same process (see io/src/nifti.cpp).
find_package(ITK REQUIRED COMPONENTS ITKCommon ITKIOImageBase ITKIOMeta ITKConnectedComponents)
include(${ITK_USE_FILE})
# nifticlib (libnifti2-dev, libznz-dev). Debian's NIFTIConfig.cmake names files it does not ship
# (/usr/lib/libznz.so.3.0.0, the nifti_tool binaries), so the library is found directly.
find_path(NIFTI_INCLUDE_DIR nifti2_io.h PATH_SUFFIXES nifti REQUIRED)
find_library(NIFTI2_LIBRARY nifti2 REQUIRED)
find_library(ZNZ_LIBRARY znz REQUIRED)
file(GLOB VOBJ_IO_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(vobj_io ${VOBJ_IO_SOURCES})
add_library(vobj::io ALIAS vobj_io)
# ITK 5.2's neighbourhood iterator (inside ConnectedComponentImageFilter, src/segment.cpp) adds an
# offset to a null pointer for its unused boundary buffer: undefined behaviour UBSan stops at, in
# a header we cannot change. That one check is off for that one file; the rest of UBSan stays on.
if(VOBJ_SANITIZE)
  set_source_files_properties(src/segment.cpp PROPERTIES COMPILE_OPTIONS -fno-sanitize=pointer-overflow)
endif()
target_include_directories(vobj_io PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(vobj_io PUBLIC vobj::core
                      PRIVATE ${NIFTI2_LIBRARY} ${ZNZ_LIBRARY} DCMTK::dcmseg DCMTK::dcmfg DCMTK::dcmiod ${DCMTK_LIBRARIES} ${ITK_LIBRARIES} nlohmann_json::nlohmann_json
                              vobj::warnings)
# BEFORE: nifti2_io.h includes <znzlib.h>, and ITK's include directory has its own znzlib.h.
target_include_directories(vobj_io SYSTEM BEFORE PRIVATE ${NIFTI_INCLUDE_DIR})
target_include_directories(vobj_io SYSTEM PRIVATE ${DCMTK_INCLUDE_DIRS})
# OpenJPEG decodes the JPEG 2000 codestreams DCMTK extracts (io/src/jpeg2000.cpp).
find_package(PkgConfig REQUIRED)
pkg_check_modules(OPENJP2 REQUIRED IMPORTED_TARGET libopenjp2)
target_link_libraries(vobj_io PRIVATE PkgConfig::OPENJP2)
