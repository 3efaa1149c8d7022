#pragma once
// Helpers shared by the io/ DICOM sources (not installed).
#include <cstdint>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

class DcmItem;
class DcmTagKey;

namespace vobj::io {
struct DicomFile;
struct DicomFrame;
}  // namespace vobj::io

namespace vobj::io::detail {

std::string trim(const char* s);
// "(gggg,eeee) Keyword"
std::string tagName(std::uint16_t group, std::uint16_t element, const char* keyword);
// "(gggg,eeee) Keyword" of a tag DCMTK's dictionary knows.
std::string tagOf(const DcmTagKey& key);
// Throws DicomError(message) naming `file` and the tag.
[[noreturn]] void fail(const std::filesystem::path& file, const DcmTagKey& key, const std::string& message);
// The element's value as one trimmed string (all components, backslash separated); "" when absent.
std::string str(DcmItem& item, const DcmTagKey& key);
// Functional group macro `sequence` for one frame: the per-frame item wins over the shared one;
// nullptr when neither has it.
DcmItem* functionalGroup(DcmItem* perFrame, DcmItem* shared, const DcmTagKey& sequence);
// Part 10 preamble, or a bare dataset that starts with a group 0002/0008 element.
bool looksLikeDicom(const std::filesystem::path& path, std::uintmax_t size);
// Registers the DCMTK decoders (RLE, JPEG, JPEG-LS) once per process.
void registerCodecs();

// dicom_private.cpp
// Numbers of the private element `low` in the block of `creator` (PS3.5 7.8.1) in `group`; an UN
// value (implicit VR) is read as binaryKind 'S' (string), 'D' (float64), 'F' (float32), 'U' (uint16).
std::vector<double> privateNumbers(DcmItem& item, std::uint16_t group, const char* creator, std::uint8_t low,
                                   char binaryKind);
// A Siemens CSA header (SV10 or the older form): element name -> its first VM values.
using CsaHeader = std::map<std::string, std::vector<std::string>>;
CsaHeader parseCsa(const std::uint8_t* p, std::size_t n);
CsaHeader csaImageHeader(DcmItem& item);  // (0029,xx10) of the "SIEMENS CSA HEADER" block
// Turns a mosaic file's single frame into its tiles (DicomFile::mosaic); throws DicomError.
void applyMosaic(DcmItem& ds, DicomFile& f);
// b-value and gradient from Siemens, GE and Philips private elements, where the standard ones are absent.
void readPrivateDiffusion(DcmItem& ds, DicomFrame& f);

}  // namespace vobj::io::detail
