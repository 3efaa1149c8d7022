#pragma once
// Helpers shared by the io/ DICOM sources (not installed).
#include <cstdint>
#include <filesystem>
#include <string>

namespace vobj::io::detail {

std::string trim(const char* s);
// "(gggg,eeee) Keyword"
std::string tagName(std::uint16_t group, std::uint16_t element, const char* keyword);
// Part 10 preamble, or a bare dataset that starts with a group 0002/0008 element.
bool looksLikeDicom(const std::filesystem::path& path, std::uintmax_t size);
// Registers the DCMTK decoders (RLE, JPEG, JPEG-LS) once per process.
void registerCodecs();

}  // namespace vobj::io::detail
