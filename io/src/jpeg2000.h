// JPEG 2000 codestreams (and JP2 files) of DICOM frames, decoded with OpenJPEG (libopenjp2) from
// memory. Every failure comes back as a reason, never as a crash or an exception: GDCM's codec,
// used before, dereferenced an uninitialised image when OpenJPEG could not read a corrupt header
// (tests/fuzz/regressions/dicom_pixels/j2k_unreadable_header_gdcm_wild_read).
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace vobj::io::detail {

struct J2kInfo {
  unsigned width = 0, height = 0, components = 0;
  unsigned precision = 0;  // bits per sample of the first component
  bool isSigned = false;
};

struct J2kImage {
  J2kInfo info;
  std::vector<std::vector<std::int32_t>> planes;  // one per component, width x height, row by row
};

// The image and component sizes (SIZ) alone; nothing is decoded.
std::optional<J2kInfo> readJ2kHeader(const std::uint8_t* bytes, std::size_t n, std::string& why);

// The whole image. Components with subsampling or of different sizes are refused (DICOM's
// JPEG 2000 frames have none).
std::optional<J2kImage> decodeJ2k(const std::uint8_t* bytes, std::size_t n, std::string& why);

}  // namespace vobj::io::detail
