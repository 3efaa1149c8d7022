# vobj::io: DICOM through DCMTK, JPEG 2000 through ITK, NIfTI through nifticlib, threshold regions
# (connected components) through ITK. ITK headers stay in .cpp files.
find_package(DCMTK REQUIRED)
# No ITKIONIFTI: its libITKniftiio exports nifticlib's symbol names with NIfTI-1-only structs and
# would clash with libnifti2 in the same process (see io/src/nifti.cpp).
find_package(ITK REQUIRED COMPONENTS ITKCommon ITKIOImageBase ITKIOGDCM ITKIOMeta ITKConnectedComponents)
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
                      PRIVATE ${NIFTI2_LIBRARY} ${ZNZ_LIBRARY} ${DCMTK_LIBRARIES} ${ITK_LIBRARIES} nlohmann_json::nlohmann_json
                              vobj::warnings)
# BEFORE: nifti2_io.h includes <znzlib.h>, and ITK's include directory has its own znzlib.h.
target_include_directories(vobj_io SYSTEM BEFORE PRIVATE ${NIFTI_INCLUDE_DIR})
target_include_directories(vobj_io SYSTEM PRIVATE ${DCMTK_INCLUDE_DIRS})
# GDCM (its JPEG 2000 codec decodes the codestreams) prints warnings to the console on odd streams; its
# trace switches live in gdcmCommon. Problems reach the user as typed errors and volume warnings.
find_path(GDCM_TRACE_INCLUDE_DIR gdcmTrace.h PATH_SUFFIXES gdcm-3.0 REQUIRED)
find_library(GDCM_COMMON_LIBRARY gdcmCommon REQUIRED)
# gdcmMSFF/gdcmDSED: JPEG2000Codec::GetHeaderInfo() reads a JPEG 2000 stream's image size before
# decoding (io/src/dicom_pixels.cpp, checkStreamHeaders()), and its codec decodes them.
find_library(GDCM_MSFF_LIBRARY gdcmMSFF REQUIRED)
find_library(GDCM_DSED_LIBRARY gdcmDSED REQUIRED)
target_include_directories(vobj_io SYSTEM PRIVATE ${GDCM_TRACE_INCLUDE_DIR})
target_link_libraries(vobj_io PRIVATE ${GDCM_MSFF_LIBRARY} ${GDCM_DSED_LIBRARY} ${GDCM_COMMON_LIBRARY})
