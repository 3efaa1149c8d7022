// Vendor private elements: Siemens CSA headers and mosaics, private diffusion tags.
#include <dcmtk/config/osconfig.h>
#include <dcmtk/dcmdata/dcdeftag.h>
#include <dcmtk/dcmdata/dcelem.h>
#include <dcmtk/dcmdata/dcitem.h>

#include <cmath>
#include <cstring>

#include "dicom_internal.h"
#include "vobj/core/error.h"
#include "vobj/io/dicom.h"

namespace vobj::io::detail {

namespace {

// The element (group, xx<<8 | low) of the block whose private creator (group, 00xx) is `creator`
// (PS3.5 7.8.1): blocks are assigned per file, so the creator decides, never a fixed element.
DcmElement* privateElement(DcmItem& item, std::uint16_t group, const char* creator, std::uint8_t low) {
  for (std::uint16_t block = 0x10; block <= 0xFF; ++block) {
    OFString c;
    if (item.findAndGetOFString(DcmTagKey(group, block), c).bad()) continue;
    if (trim(c.c_str()) != creator) continue;
    DcmElement* e = nullptr;
    if (item.findAndGetElement(DcmTagKey(group, std::uint16_t(block << 8 | low)), e).good()) return e;
    return nullptr;
  }
  return nullptr;
}

std::vector<double> parseNumbers(const std::string& s) {
  std::vector<double> out;
  std::size_t at = 0;
  while (at <= s.size()) {
    const std::size_t end = std::min(s.find('\\', at), s.size());
    const std::string part = trim(s.substr(at, end - at).c_str());
    char* stop = nullptr;
    const double v = std::strtod(part.c_str(), &stop);
    if (part.empty() || stop != part.c_str() + part.size() || !std::isfinite(v)) return {};
    out.push_back(v);
    at = end + 1;
  }
  return out;
}

}  // namespace

std::vector<double> privateNumbers(DcmItem& item, std::uint16_t group, const char* creator, std::uint8_t low,
                                   char binaryKind) {
  DcmElement* e = privateElement(item, group, creator, low);
  if (!e || e->getLength() == 0) return {};
  const DcmEVR vr = e->getVR();
  std::vector<double> out;
  if (vr == EVR_IS || vr == EVR_DS || vr == EVR_LO || vr == EVR_SH) {
    OFString s;
    if (e->getOFStringArray(s).good()) return parseNumbers(s.c_str());
    return {};
  }
  if (vr == EVR_FD || vr == EVR_FL || vr == EVR_US || vr == EVR_SS || vr == EVR_SL || vr == EVR_UL) {
    for (unsigned long i = 0; i < e->getVM(); ++i) {
      Float64 d = 0;
      if (vr == EVR_FD && e->getFloat64(d, i).good()) out.push_back(d);
      Float32 f = 0;
      if (vr == EVR_FL && e->getFloat32(f, i).good()) out.push_back(f);
      Uint16 u = 0;
      if (vr == EVR_US && e->getUint16(u, i).good()) out.push_back(u);
      Sint16 s = 0;
      if (vr == EVR_SS && e->getSint16(s, i).good()) out.push_back(s);
      Sint32 sl = 0;
      if (vr == EVR_SL && e->getSint32(sl, i).good()) out.push_back(sl);
      Uint32 ul = 0;
      if (vr == EVR_UL && e->getUint32(ul, i).good()) out.push_back(ul);
    }
    return out;
  }
  // UN (implicit VR without a private dictionary): the bytes as stored, little endian.
  Uint8* p = nullptr;
  if (e->getUint8Array(p).bad() || !p) return {};
  const std::size_t n = e->getLength();
  if (binaryKind == 'S') return parseNumbers(std::string(reinterpret_cast<const char*>(p), n));
  const std::size_t size = binaryKind == 'D' ? 8 : binaryKind == 'F' ? 4 : 2;
  for (std::size_t at = 0; at + size <= n; at += size) {
    if (binaryKind == 'D') {
      double d;
      std::memcpy(&d, p + at, 8);
      out.push_back(d);
    } else if (binaryKind == 'F') {
      float f;
      std::memcpy(&f, p + at, 4);
      out.push_back(f);
    } else {
      std::uint16_t u;
      std::memcpy(&u, p + at, 2);
      out.push_back(u);
    }
  }
  return out;
}

CsaHeader parseCsa(const std::uint8_t* p, std::size_t n) {
  CsaHeader out;
  auto i32 = [&](std::size_t at) {
    std::int32_t v = 0;
    if (at + 4 <= n) std::memcpy(&v, p + at, 4);
    return v;
  };
  std::size_t at = 0;
  const bool csa2 = n >= 4 && std::memcmp(p, "SV10", 4) == 0;
  if (csa2) at = 8;
  const std::int32_t tags = i32(at);
  if (tags <= 0 || tags > 1000) return out;
  at += 8;
  std::int32_t firstItems = -1;
  for (std::int32_t t = 0; t < tags && at + 84 <= n; ++t) {
    const std::string name(reinterpret_cast<const char*>(p + at), strnlen(reinterpret_cast<const char*>(p + at), 64));
    const std::int32_t vm = i32(at + 64);
    const std::int32_t items = i32(at + 76);
    if (firstItems < 0) firstItems = items;
    at += 84;
    if (items < 0 || items > 10000) return out;
    std::vector<std::string> values;
    for (std::int32_t k = 0; k < items; ++k) {
      if (at + 16 > n) return out;
      std::int32_t len = csa2 ? i32(at + 4) : i32(at) - firstItems;
      if (!csa2 && (len < 0 || at + 16 + std::size_t(len) > n)) len = i32(at + 4);
      at += 16;
      if (len < 0 || at + std::size_t(len) > n) return out;
      if (k < vm)
        values.push_back(trim(std::string(reinterpret_cast<const char*>(p + at), strnlen(reinterpret_cast<const char*>(p + at), std::size_t(len))).c_str()));
      at += (std::size_t(len) + 3) / 4 * 4;
    }
    out[name] = std::move(values);
  }
  return out;
}

CsaHeader csaImageHeader(DcmItem& item) {
  DcmElement* e = privateElement(item, 0x0029, "SIEMENS CSA HEADER", 0x10);
  Uint8* p = nullptr;
  if (!e || e->getUint8Array(p).bad() || !p) return {};
  return parseCsa(p, e->getLength());
}

// Tiles of a mosaic as frames, as nibabel's MosaicWrapper and dcm2niix place them: tile k lies at
// the first tile's position + k * spacing along the slice normal; the first tile's position is
// the stored corner moved by half of (stored size - tile size) along rows and columns.
void applyMosaic(DcmItem& ds, DicomFile& f) {
  const ErrorContext where{f.path.string(), "(0019,100A) NumberOfImagesInMosaic", ""};
  const CsaHeader csa = csaImageHeader(ds);
  int tiles = 0;
  if (auto it = csa.find("NumberOfImagesInMosaic"); it != csa.end() && !it->second.empty())
    tiles = std::atoi(it->second.front().c_str());
  if (tiles <= 0) {
    const auto v = privateNumbers(ds, 0x0019, "SIEMENS MR HEADER", 0x0A, 'U');
    if (!v.empty()) tiles = int(v.front());
  }
  if (tiles <= 0) throw DicomError("ImageType MOSAIC without a number of tiles (CSA header or (0019,100A))", where);
  const int perRow = int(std::ceil(std::sqrt(double(tiles))));
  if (f.rows % perRow || f.columns % perRow || f.frames.size() != 1 || f.numberOfFrames != 1)
    throw DicomError(std::to_string(tiles) + " mosaic tiles (" + std::to_string(perRow) + " across) do not divide a " +
                         std::to_string(f.rows) + "x" + std::to_string(f.columns) + " single-frame image",
                     ErrorContext{f.path.string(),
                                  f.numberOfFrames != 1 ? "(0028,0008) NumberOfFrames"
                                  : f.columns % perRow  ? "(0028,0011) Columns"
                                  : f.rows % perRow     ? "(0028,0010) Rows"
                                                        : where.tag,
                                  ""});
  DicomFrame base = f.frames.front();
  if (!base.position || !base.orientation || !base.pixelSpacing)
    throw DicomError("mosaic without ImagePositionPatient, ImageOrientationPatient or PixelSpacing", where);
  const int tileRows = f.rows / perRow, tileColumns = f.columns / perRow;
  const auto& o = *base.orientation;
  const dvec3 r(o[0], o[1], o[2]), c(o[3], o[4], o[5]);
  dvec3 normal = glm::cross(r, c);
  if (auto it = csa.find("SliceNormalVector"); it != csa.end() && it->second.size() == 3) {
    const dvec3 v(std::atof(it->second[0].c_str()), std::atof(it->second[1].c_str()), std::atof(it->second[2].c_str()));
    if (std::abs(glm::length(v) - 1.0) < 1e-2) normal = glm::normalize(v);
  }
  double spacing = f.spacingBetweenSlices.value_or(base.sliceThickness.value_or(1.0));
  if (!std::isfinite(spacing) || !(spacing > 0.0)) spacing = 1.0;
  const auto& ps = *base.pixelSpacing;  // between rows, between columns
  const dvec3 first = *base.position + r * (ps[1] * double(f.columns - tileColumns) / 2.0) +
                      c * (ps[0] * double(f.rows - tileRows) / 2.0);
  f.mosaic = DicomMosaic{tiles, perRow, f.rows, f.columns};
  f.rows = tileRows;
  f.columns = tileColumns;
  f.frames.clear();
  for (int k = 0; k < tiles; ++k) {
    DicomFrame t = base;
    t.index = k;
    t.position = first + normal * (spacing * k);
    f.frames.push_back(t);
  }
}

void readPrivateDiffusion(DcmItem& ds, DicomFrame& f) {
  if (!f.bValue) {
    if (auto v = privateNumbers(ds, 0x0019, "SIEMENS MR HEADER", 0x0C, 'S'); !v.empty()) f.bValue = v.front();
    else if (auto p = privateNumbers(ds, 0x2001, "Philips Imaging DD 001", 0x03, 'F'); !p.empty()) f.bValue = p.front();
    // GE: the first of (0043,1039) slop_int_6..9, with 1e9 added on some software versions.
    else if (auto g = privateNumbers(ds, 0x0043, "GEMS_PARM_01", 0x39, 'S'); !g.empty()) f.bValue = std::fmod(g.front(), 1e9);
  }
  if (!f.gradient) {
    if (auto v = privateNumbers(ds, 0x0019, "SIEMENS MR HEADER", 0x0E, 'D'); v.size() == 3) f.gradient = dvec3(v[0], v[1], v[2]);
    const auto px = privateNumbers(ds, 0x2005, "Philips MR Imaging DD 001", 0xB0, 'F');
    const auto py = privateNumbers(ds, 0x2005, "Philips MR Imaging DD 001", 0xB1, 'F');
    const auto pz = privateNumbers(ds, 0x2005, "Philips MR Imaging DD 001", 0xB2, 'F');
    if (!f.gradient && px.size() == 1 && py.size() == 1 && pz.size() == 1) f.gradient = dvec3(px[0], py[0], pz[0]);
    const auto gx = privateNumbers(ds, 0x0019, "GEMS_ACQU_01", 0xBB, 'S');
    const auto gy = privateNumbers(ds, 0x0019, "GEMS_ACQU_01", 0xBC, 'S');
    const auto gz = privateNumbers(ds, 0x0019, "GEMS_ACQU_01", 0xBD, 'S');
    if (!f.gradient && gx.size() == 1 && gy.size() == 1 && gz.size() == 1) f.gradient = dvec3(gx[0], gy[0], gz[0]);
  }
}

}  // namespace vobj::io::detail
