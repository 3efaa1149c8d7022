#pragma once
// A tiny explicit-VR little-endian DICOM writer for tests and benchmarks: small, valid files whose
// every byte is known, so each can be corrupted in one precise way.
#include <cstdint>
#include <algorithm>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <optional>
#include <string>
#include <vector>

namespace vobj::test {

struct SynthSlice {
  int rows = 4, columns = 3, frames = 1;
  int bitsAllocated = 16, bitsStored = 16, highBit = 15, pixelRepresentation = 1;
  std::string studyUid = "1.2.3.4", seriesUid = "1.2.3.4.1", sopUid = "1.2.3.4.1.1", modality = "CT";
  std::string description = "synthetic";
  std::string position = "0\\0\\0";                     // "" leaves ImagePositionPatient out
  std::string orientation = "1\\0\\0\\0\\1\\0";        // "" leaves ImageOrientationPatient out
  std::string pixelSpacing = "0.5\\0.7";
  std::string photometric = "MONOCHROME2";
  std::string slope = "1", intercept = "0";
  int instanceNumber = 1;
  std::optional<std::string> triggerTime, acquisitionTime, cardiacImages;
  std::vector<std::uint16_t> pixels;  // rows*columns*frames words (16-bit only); zeros when empty
  std::optional<std::uint32_t> pixelLengthOverride;  // a Pixel Data length that lies
  std::optional<std::size_t> pixelWords;             // words actually written (default: all)
  // More elements: (group << 16 | element) -> {VR, value as written}. Replaces a default one.
  std::map<std::uint32_t, std::pair<std::string, std::string>> extra;
};

namespace synth {
inline void put16(std::string& s, std::uint16_t v) { s.append(reinterpret_cast<const char*>(&v), 2); }
inline void put32(std::string& s, std::uint32_t v) { s.append(reinterpret_cast<const char*>(&v), 4); }
inline void element(std::string& s, std::uint16_t g, std::uint16_t e, const char* vr, std::string value,
                    std::optional<std::uint32_t> lengthOverride = std::nullopt) {
  if (value.size() % 2) value += (std::string(vr) == "UI" || std::string(vr) == "OB") ? '\0' : ' ';
  put16(s, g);
  put16(s, e);
  s.append(vr, 2);
  const std::string v(vr);
  if (v == "OB" || v == "OW" || v == "SQ" || v == "UN" || v == "UT") {
    put16(s, 0);
    put32(s, lengthOverride.value_or(std::uint32_t(value.size())));
  } else {
    put16(s, std::uint16_t(value.size()));
  }
  s += value;
}
inline std::string us(std::uint16_t v) { return std::string(reinterpret_cast<const char*>(&v), 2); }
}  // namespace synth

inline std::string synthDicomBytes(const SynthSlice& d) {
  using namespace synth;
  std::string meta;
  element(meta, 0x0002, 0x0001, "OB", std::string("\0\1", 2));
  element(meta, 0x0002, 0x0002, "UI", "1.2.840.10008.5.1.4.1.1.2");
  element(meta, 0x0002, 0x0003, "UI", d.sopUid);
  element(meta, 0x0002, 0x0010, "UI", "1.2.840.10008.1.2.1");
  std::string out(128, '\0');
  out += "DICM";
  const std::uint32_t metaLength = std::uint32_t(meta.size());
  element(out, 0x0002, 0x0000, "UL", std::string(reinterpret_cast<const char*>(&metaLength), 4));
  out += meta;
  std::map<std::uint32_t, std::pair<const char*, std::string>> ds;
  auto set = [&](std::uint16_t g, std::uint16_t e, const char* vr, const std::string& v) {
    ds[(std::uint32_t(g) << 16) | e] = {vr, v};
  };
  set(0x0008, 0x0016, "UI", "1.2.840.10008.5.1.4.1.1.2");
  set(0x0008, 0x0018, "UI", d.sopUid);
  set(0x0008, 0x0060, "CS", d.modality);
  set(0x0008, 0x103E, "LO", d.description);
  if (d.acquisitionTime) set(0x0008, 0x0032, "TM", *d.acquisitionTime);
  if (d.triggerTime) set(0x0018, 0x1060, "DS", *d.triggerTime);
  if (d.cardiacImages) set(0x0018, 0x1090, "IS", *d.cardiacImages);
  set(0x0020, 0x000D, "UI", d.studyUid);
  set(0x0020, 0x000E, "UI", d.seriesUid);
  set(0x0020, 0x0013, "IS", std::to_string(d.instanceNumber));
  if (!d.position.empty()) set(0x0020, 0x0032, "DS", d.position);
  if (!d.orientation.empty()) set(0x0020, 0x0037, "DS", d.orientation);
  set(0x0020, 0x0052, "UI", "1.2.3.4.9");
  set(0x0028, 0x0002, "US", us(1));
  set(0x0028, 0x0004, "CS", d.photometric);
  if (d.frames != 1) set(0x0028, 0x0008, "IS", std::to_string(d.frames));
  set(0x0028, 0x0010, "US", us(std::uint16_t(d.rows)));
  set(0x0028, 0x0011, "US", us(std::uint16_t(d.columns)));
  if (!d.pixelSpacing.empty()) set(0x0028, 0x0030, "DS", d.pixelSpacing);
  set(0x0028, 0x0100, "US", us(std::uint16_t(d.bitsAllocated)));
  set(0x0028, 0x0101, "US", us(std::uint16_t(d.bitsStored)));
  set(0x0028, 0x0102, "US", us(std::uint16_t(d.highBit)));
  set(0x0028, 0x0103, "US", us(std::uint16_t(d.pixelRepresentation)));
  set(0x0028, 0x1052, "DS", d.intercept);
  set(0x0028, 0x1053, "DS", d.slope);
  for (const auto& [key, v] : d.extra) ds[key] = {v.first.c_str(), v.second};
  for (const auto& [key, v] : ds) element(out, std::uint16_t(key >> 16), std::uint16_t(key & 0xFFFF), v.first, v.second);
  std::vector<std::uint16_t> px = d.pixels;
  px.resize(d.pixelWords.value_or(std::size_t(d.rows) * std::size_t(d.columns) * std::size_t(std::max(1, d.frames))));
  element(out, 0x7FE0, 0x0010, "OW", std::string(reinterpret_cast<const char*>(px.data()), px.size() * 2),
          d.pixelLengthOverride);
  return out;
}

inline void writeFile(const std::filesystem::path& p, const std::string& bytes) {
  std::filesystem::create_directories(p.parent_path());
  std::ofstream(p, std::ios::binary).write(bytes.data(), std::streamsize(bytes.size()));
}

// A fresh empty folder under the system temp dir, named after the test.
inline std::filesystem::path freshDir(const std::string& name) {
  const auto d = std::filesystem::temp_directory_path() / ("vobj_test_" + name);
  std::filesystem::remove_all(d);
  std::filesystem::create_directories(d);
  return d;
}

}  // namespace vobj::test
