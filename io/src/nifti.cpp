// NIfTI-1/-2 codec. The header is parsed here rather than by ITK 5.2's NiftiImageIO because that
// reader (checked by experiment on Debian 12's 5.2.1) does not open NIfTI-2 at all, keeps only the
// rotation of the sform (a gantry-tilt shear is lost), converts scaled integer data to float, and
// picks qform over sform when their handedness differs, where nibabel, FSL and SPM use the sform.
// docs/nifti.md has the details and the cases. zlib reads plain and gzip files alike.
#include "vobj/io/nifti.h"

#include <zlib.h>

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <memory>
#include <sstream>
#include <string>

#include "vobj/core/error.h"

namespace vobj::io {
namespace {

namespace fs = std::filesystem;

[[noreturn]] void fail(const fs::path& path, const std::string& message) {
  throw IoError(message, ErrorContext{path.string(), "", ""});
}

std::string lowerName(const fs::path& p) {
  std::string s = p.filename().string();
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return char(std::tolower(c)); });
  return s;
}
bool endsWith(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() && s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

struct GzCloser {
  void operator()(gzFile_s* f) const {
    if (f) gzclose(f);
  }
};
using GzPtr = std::unique_ptr<gzFile_s, GzCloser>;

GzPtr openRead(const fs::path& path) {
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) fail(path, "no such file");
  gzFile f = gzopen(path.c_str(), "rb");
  if (!f) fail(path, "cannot open for reading");
  gzbuffer(f, 1 << 17);
  return GzPtr(f);
}

// Reads up to n bytes; returns the count actually read (short at end of file).
std::size_t readBytes(gzFile f, void* dst, std::size_t n, const fs::path& path) {
  std::size_t done = 0;
  auto* out = static_cast<unsigned char*>(dst);
  while (done < n) {
    const unsigned chunk = unsigned(std::min<std::size_t>(n - done, 1u << 30));
    const int got = gzread(f, out + done, chunk);
    if (got < 0) {
      int err = 0;
      const char* msg = gzerror(f, &err);
      fail(path, std::string("read error (corrupt gzip stream?): ") + (msg ? msg : "?"));
    }
    if (got == 0) break;
    done += std::size_t(got);
  }
  return done;
}

// ---- header -------------------------------------------------------------------------------------

struct Header {
  int version = 1;
  bool swap = false;
  bool singleFile = true;  // n+1 / n+2: data in the same file
  std::array<std::int64_t, 8> dim{};
  std::array<double, 8> pixdim{};
  int datatype = 0;
  int bitpix = 0;
  std::int64_t voxOffset = 0;
  double sclSlope = 0, sclInter = 0, toffset = 0;
  int xyztUnits = 0;
  int qformCode = 0, sformCode = 0;
  double qb = 0, qc = 0, qd = 0, qx = 0, qy = 0, qz = 0;
  std::array<std::array<double, 4>, 3> srow{};
  std::string descrip;
  int intentCode = 0;
};

template <class T>
T get(const unsigned char* p, std::size_t offset, bool swap) {
  T v;
  std::memcpy(&v, p + offset, sizeof(T));
  if (swap) {
    unsigned char b[sizeof(T)];
    std::memcpy(b, &v, sizeof(T));
    std::reverse(b, b + sizeof(T));
    std::memcpy(&v, b, sizeof(T));
  }
  return v;
}

std::uint32_t byteswap32(std::uint32_t v) {
  return (v >> 24) | ((v >> 8) & 0xff00u) | ((v << 8) & 0xff0000u) | (v << 24);
}

Header parseHeader(gzFile f, const fs::path& path) {
  unsigned char buf[540] = {};
  const std::size_t got = readBytes(f, buf, 4, path);
  if (got < 4) fail(path, "file too short for a NIfTI header (" + std::to_string(got) + " bytes)");
  std::uint32_t size;
  std::memcpy(&size, buf, 4);
  Header h;
  if (size == 348 || byteswap32(size) == 348) {
    h.version = 1;
    h.swap = size != 348;
  } else if (size == 540 || byteswap32(size) == 540) {
    h.version = 2;
    h.swap = size != 540;
  } else {
    fail(path, "not a NIfTI file (sizeof_hdr is " + std::to_string(size) + ", expected 348 or 540)");
  }
  const std::size_t hdrSize = h.version == 1 ? 348 : 540;
  const std::size_t rest = readBytes(f, buf + 4, hdrSize - 4, path);
  if (rest < hdrSize - 4)
    fail(path, "truncated NIfTI header (" + std::to_string(rest + 4) + " of " + std::to_string(hdrSize) +
                   " bytes)");
  const bool sw = h.swap;
  auto cstr = [&](std::size_t off, std::size_t n) {
    std::string s(reinterpret_cast<const char*>(buf + off), n);
    s.resize(std::strlen(s.c_str()));
    return s;
  };
  if (h.version == 1) {
    const char* m = reinterpret_cast<const char*>(buf + 344);
    if (std::memcmp(m, "n+1\0", 4) == 0)
      h.singleFile = true;
    else if (std::memcmp(m, "ni1\0", 4) == 0)
      h.singleFile = false;
    else
      fail(path, "no NIfTI-1 magic (\"n+1\" or \"ni1\"): Analyze 7.5 or another format, not supported");
    for (int i = 0; i < 8; ++i) h.dim[i] = get<std::int16_t>(buf, 40 + 2 * i, sw);
    h.intentCode = get<std::int16_t>(buf, 68, sw);
    h.datatype = get<std::int16_t>(buf, 70, sw);
    h.bitpix = get<std::int16_t>(buf, 72, sw);
    for (int i = 0; i < 8; ++i) h.pixdim[i] = get<float>(buf, 76 + 4 * i, sw);
    h.voxOffset = std::int64_t(get<float>(buf, 108, sw));
    h.sclSlope = get<float>(buf, 112, sw);
    h.sclInter = get<float>(buf, 116, sw);
    h.xyztUnits = buf[123];
    h.toffset = get<float>(buf, 136, sw);
    h.descrip = cstr(148, 80);
    h.qformCode = get<std::int16_t>(buf, 252, sw);
    h.sformCode = get<std::int16_t>(buf, 254, sw);
    h.qb = get<float>(buf, 256, sw);
    h.qc = get<float>(buf, 260, sw);
    h.qd = get<float>(buf, 264, sw);
    h.qx = get<float>(buf, 268, sw);
    h.qy = get<float>(buf, 272, sw);
    h.qz = get<float>(buf, 276, sw);
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 4; ++c) h.srow[r][c] = get<float>(buf, 280 + 16 * r + 4 * c, sw);
  } else {
    const char* m = reinterpret_cast<const char*>(buf + 4);
    if (std::memcmp(m, "n+2\0\r\n\032\n", 8) == 0)
      h.singleFile = true;
    else if (std::memcmp(m, "ni2\0\r\n\032\n", 8) == 0)
      h.singleFile = false;
    else
      fail(path, "no NIfTI-2 magic (\"n+2\" or \"ni2\" with its 4 check bytes)");
    h.datatype = get<std::int16_t>(buf, 12, sw);
    h.bitpix = get<std::int16_t>(buf, 14, sw);
    for (int i = 0; i < 8; ++i) h.dim[i] = get<std::int64_t>(buf, 16 + 8 * i, sw);
    for (int i = 0; i < 8; ++i) h.pixdim[i] = get<double>(buf, 104 + 8 * i, sw);
    h.voxOffset = get<std::int64_t>(buf, 168, sw);
    h.sclSlope = get<double>(buf, 176, sw);
    h.sclInter = get<double>(buf, 184, sw);
    h.toffset = get<double>(buf, 216, sw);
    h.descrip = cstr(240, 80);
    h.qformCode = get<std::int32_t>(buf, 344, sw);
    h.sformCode = get<std::int32_t>(buf, 348, sw);
    h.qb = get<double>(buf, 352, sw);
    h.qc = get<double>(buf, 360, sw);
    h.qd = get<double>(buf, 368, sw);
    h.qx = get<double>(buf, 376, sw);
    h.qy = get<double>(buf, 384, sw);
    h.qz = get<double>(buf, 392, sw);
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 4; ++c) h.srow[r][c] = get<double>(buf, 400 + 32 * r + 8 * c, sw);
    h.xyztUnits = get<std::int32_t>(buf, 500, sw);
    h.intentCode = get<std::int32_t>(buf, 504, sw);
  }
  return h;
}

int bytesPerVoxel(int datatype) {
  switch (datatype) {
    case 2:
    case 256:
      return 1;  // uint8, int8
    case 4:
    case 512:
      return 2;  // int16, uint16
    case 8:
    case 768:
    case 16:
      return 4;  // int32, uint32, float32
    case 64:
    case 1024:
    case 1280:
      return 8;  // float64, int64, uint64
    default:
      return 0;
  }
}

const char* datatypeName(int datatype) {
  switch (datatype) {
    case 32:
      return "complex64";
    case 128:
      return "RGB24";
    case 1536:
      return "float128";
    case 1792:
      return "complex128";
    case 2048:
      return "complex256";
    case 2304:
      return "RGBA32";
    default:
      return "unknown";
  }
}

double spatialScaleToMm(int units) {
  switch (units & 0x07) {
    case 1:
      return 1000.0;  // metres
    case 3:
      return 0.001;  // micrometres
    default:
      return 1.0;  // mm or unknown
  }
}
double timeScaleToMs(int units) {
  switch (units & 0x38) {
    case 16:
      return 1.0;  // ms
    case 24:
      return 0.001;  // us
    default:
      return 1000.0;  // s or unknown
  }
}

// RAS mm from voxel, following the rule in nifti.h.
dmat4 rasFromVoxel(const Header& h, const fs::path& path, std::vector<std::string>& warnings) {
  auto finite = [](double v) { return std::isfinite(v); };
  dmat4 qform(1.0);
  bool haveQ = false;
  if (h.qformCode > 0) {
    const double b = h.qb, c = h.qc, d = h.qd;
    double a = 1.0 - (b * b + c * c + d * d);
    // Rounding in the stored quaternion can make a slightly negative; the standard normalises.
    double bb = b, cc = c, dd = d;
    if (a < 1e-7) {
      const double n = std::sqrt(b * b + c * c + d * d);
      bb /= n, cc /= n, dd /= n;
      a = 0.0;
    } else {
      a = std::sqrt(a);
    }
    const dmat3 r = glm::transpose(
        dmat3(a * a + bb * bb - cc * cc - dd * dd, 2 * (bb * cc - a * dd), 2 * (bb * dd + a * cc),
              2 * (bb * cc + a * dd), a * a + cc * cc - bb * bb - dd * dd, 2 * (cc * dd - a * bb),
              2 * (bb * dd - a * cc), 2 * (cc * dd + a * bb), a * a + dd * dd - cc * cc - bb * bb));
    const double qfac = h.pixdim[0] < 0 ? -1.0 : 1.0;
    const dvec3 s(std::abs(h.pixdim[1]), std::abs(h.pixdim[2]), std::abs(h.pixdim[3]) * qfac);
    for (int col = 0; col < 3; ++col) qform[col] = dvec4(r[col] * s[col], 0.0);
    qform[3] = dvec4(h.qx, h.qy, h.qz, 1.0);
    haveQ = isFinite(qform) && std::isfinite(a);
  }
  dmat4 sform(1.0);
  bool haveS = false;
  if (h.sformCode > 0) {
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 4; ++c) sform[c][r] = h.srow[r][c];
    haveS = isFinite(sform);
    if (!haveS) fail(path, "sform (srow_x/y/z) contains non-finite values");
  }
  dmat4 m(1.0);
  if (haveS) {
    m = sform;
    if (haveQ) {
      // Largest distance between the two mappings over the grid's corners.
      double worst = 0;
      for (int corner = 0; corner < 8; ++corner) {
        const dvec3 ijk((corner & 1) ? double(h.dim[1] - 1) : 0.0, (corner & 2) ? double(h.dim[2] - 1) : 0.0,
                        (corner & 4) ? double(std::max<std::int64_t>(h.dim[3], 1) - 1) : 0.0);
        worst = std::max(worst, glm::length(transformPoint(sform, ijk) - transformPoint(qform, ijk)));
      }
      if (worst > 1e-3) {
        std::ostringstream os;
        os << "qform and sform disagree by up to " << worst << " mm at the grid corners; sform used";
        warnings.push_back(os.str());
      }
    }
  } else if (haveQ) {
    m = qform;
  } else {
    if (h.sformCode > 0 || h.qformCode > 0) fail(path, "qform/sform contain non-finite values");
    dvec3 d(h.pixdim[1], h.pixdim[2], h.pixdim[3]);
    for (int i = 0; i < 3; ++i)
      if (!finite(d[i]) || d[i] == 0) d[i] = 1.0;
    d = glm::abs(d);
    const dvec3 n(double(h.dim[1]), double(std::max<std::int64_t>(h.dim[2], 1)),
                  double(std::max<std::int64_t>(h.dim[3], 1)));
    m = dmat4(1.0);
    m[0][0] = -d.x;
    m[1][1] = d.y;
    m[2][2] = d.z;
    m[3] = dvec4(d.x * (n.x - 1) / 2, -d.y * (n.y - 1) / 2, -d.z * (n.z - 1) / 2, 1.0);
    warnings.push_back(
        "qform_code and sform_code are 0: orientation unknown, Analyze-style centred grid assumed");
  }
  const double unit = spatialScaleToMm(h.xyztUnits);
  if (unit != 1.0)
    for (int c = 0; c < 4; ++c) m[c] = dvec4(dvec3(m[c]) * unit, m[c][3]);
  return m;
}

dmat4 lpsFromRas() {
  dmat4 f(1.0);
  f[0][0] = -1.0;
  f[1][1] = -1.0;
  return f;
}

fs::path imageFileFor(const fs::path& hdr) {
  const std::string name = lowerName(hdr);
  std::vector<fs::path> candidates;
  auto with = [&](const std::string& ext) {
    fs::path p = hdr;
    std::string s = p.filename().string();
    const std::size_t dot =
        s.rfind(endsWith(name, ".hdr.gz") ? ".hdr.gz" : (endsWith(name, ".hdr") ? ".hdr" : "."));
    s = s.substr(0, dot) + ext;
    p.replace_filename(s);
    return p;
  };
  candidates.push_back(with(".img"));
  candidates.push_back(with(".IMG"));
  candidates.push_back(with(".img.gz"));
  for (const auto& c : candidates) {
    std::error_code ec;
    if (fs::is_regular_file(c, ec)) return c;
  }
  fail(hdr,
       "header names a separate image file, but " + candidates.front().filename().string() + " is missing");
}

// Upper bound of the bytes a file can deliver: its size, or for gzip its size times deflate's
// maximum ratio (1032:1). Guards allocations against absurd dimensions.
std::uintmax_t maxDeliverable(const fs::path& path) {
  std::error_code ec;
  const std::uintmax_t size = fs::file_size(path, ec);
  if (ec) return 0;
  unsigned char magic[2] = {0, 0};
  if (FILE* f = std::fopen(path.c_str(), "rb")) {
    if (std::fread(magic, 1, 2, f) != 2) magic[0] = 0;
    std::fclose(f);
  }
  const bool gz = magic[0] == 0x1f && magic[1] == 0x8b;
  return gz ? size * 1032 + 1024 : size;
}

template <class Src>
void convertInto(const unsigned char* src, std::size_t n, bool swap, Volume& v, double slope, double inter,
                 bool applyScale) {
  auto load = [&](std::size_t i) {
    Src x;
    std::memcpy(&x, src + i * sizeof(Src), sizeof(Src));
    if (swap && sizeof(Src) > 1) {
      unsigned char b[sizeof(Src)];
      std::memcpy(b, &x, sizeof(Src));
      std::reverse(b, b + sizeof(Src));
      std::memcpy(&x, b, sizeof(Src));
    }
    return x;
  };
  switch (v.type()) {
    case VoxelType::UInt8: {
      auto out = v.voxels<std::uint8_t>();
      for (std::size_t i = 0; i < n; ++i) out[i] = std::uint8_t(load(i));
      break;
    }
    case VoxelType::Int16: {
      auto out = v.voxels<std::int16_t>();
      for (std::size_t i = 0; i < n; ++i) out[i] = std::int16_t(load(i));
      break;
    }
    case VoxelType::UInt16: {
      auto out = v.voxels<std::uint16_t>();
      for (std::size_t i = 0; i < n; ++i) out[i] = std::uint16_t(load(i));
      break;
    }
    case VoxelType::Float32: {
      auto out = v.voxels<float>();
      for (std::size_t i = 0; i < n; ++i) {
        const double x = double(load(i));
        out[i] = float(applyScale ? x * slope + inter : x);
      }
      break;
    }
  }
}

}  // namespace

std::vector<Volume> readNifti(const fs::path& path) {
  GzPtr file = openRead(path);
  const Header h = parseHeader(file.get(), path);

  const std::int64_t ndim = h.dim[0];
  if (ndim < 1 || ndim > 7) fail(path, "dim[0] is " + std::to_string(ndim) + ", expected 1..7");
  std::array<std::int64_t, 7> n{};
  for (int i = 0; i < 7; ++i) {
    n[i] = i < ndim ? h.dim[i + 1] : 1;
    if (n[i] < 1)
      fail(path, "dim[" + std::to_string(i + 1) + "] is " + std::to_string(n[i]) + ", must be positive");
    if (n[i] > (std::int64_t(1) << 31) - 1)
      fail(path, "dim[" + std::to_string(i + 1) + "] is absurdly large: " + std::to_string(n[i]));
  }
  for (int i = 4; i < 7; ++i)
    if (n[i] > 1)
      fail(path, "data with more than 4 dimensions (dim[" + std::to_string(i + 1) +
                     "] = " + std::to_string(n[i]) + ", intent " + std::to_string(h.intentCode) +
                     ") is not supported");
  const int bpv = bytesPerVoxel(h.datatype);
  if (bpv == 0)
    fail(path,
         "unsupported NIfTI datatype " + std::to_string(h.datatype) + " (" + datatypeName(h.datatype) + ")");
  if (h.bitpix != 0 && h.bitpix != bpv * 8)
    fail(path,
         "bitpix " + std::to_string(h.bitpix) + " does not match datatype " + std::to_string(h.datatype));

  const std::int64_t perVolume = n[0] * n[1] * n[2];
  if (perVolume > Volume::maxVoxels)
    fail(path, "volume of " + std::to_string(perVolume) + " voxels is too large");
  const std::uintmax_t volumeBytes = std::uintmax_t(perVolume) * std::uintmax_t(bpv);
  const std::uintmax_t totalBytes = volumeBytes * std::uintmax_t(n[3]);

  // Where the voxels are.
  fs::path dataPath = path;
  GzPtr dataFile;
  std::int64_t offset = h.voxOffset;
  if (h.singleFile) {
    const std::int64_t minOffset = h.version == 1 ? 348 : 540;
    if (offset < minOffset) {
      if (offset != 0) fail(path, "vox_offset " + std::to_string(offset) + " lies inside the header");
      offset = minOffset + 4;  // some writers leave it 0; the data then follows the extension flag
    }
  } else {
    dataPath = imageFileFor(path);
    dataFile = openRead(dataPath);
    if (offset < 0) fail(path, "negative vox_offset");
  }
  const std::uintmax_t deliverable = maxDeliverable(dataPath);
  if (std::uintmax_t(offset) > deliverable || totalBytes > deliverable - std::uintmax_t(offset))
    fail(dataPath, "dimensions " + std::to_string(n[0]) + "x" + std::to_string(n[1]) + "x" +
                       std::to_string(n[2]) + "x" + std::to_string(n[3]) + " need " +
                       std::to_string(totalBytes) + " bytes, more than the file holds");

  gzFile data = h.singleFile ? file.get() : dataFile.get();
  const std::int64_t already = h.singleFile ? (h.version == 1 ? 348 : 540) : 0;
  if (offset > already && gzseek(data, z_off_t(offset), SEEK_SET) < 0)
    fail(dataPath, "cannot seek to vox_offset " + std::to_string(offset));

  // Geometry and value mapping.
  std::vector<std::string> warnings;
  const dmat4 worldFromVoxel = lpsFromRas() * rasFromVoxel(h, path, warnings);
  if (!isFinite(worldFromVoxel)) fail(path, "orientation contains non-finite values");
  const bool scaled = std::isfinite(h.sclSlope) && h.sclSlope != 0.0 && std::isfinite(h.sclInter) &&
                      !(h.sclSlope == 1.0 && h.sclInter == 0.0);
  const double slope = scaled ? h.sclSlope : 1.0, inter = scaled ? h.sclInter : 0.0;
  VoxelType type = VoxelType::Float32;
  switch (h.datatype) {
    case 2:
      type = VoxelType::UInt8;
      break;
    case 4:
    case 256:
      type = VoxelType::Int16;
      break;
    case 512:
      type = VoxelType::UInt16;
      break;
    default:
      type = VoxelType::Float32;
      break;
  }
  const bool keepsRescale = type != VoxelType::Float32;
  const double dt = std::isfinite(h.pixdim[4]) ? h.pixdim[4] : 0.0;
  const double tScale = timeScaleToMs(h.xyztUnits);

  std::vector<Volume> out;
  out.reserve(std::size_t(n[3]));
  std::vector<unsigned char> buffer(volumeBytes);
  for (std::int64_t t = 0; t < n[3]; ++t) {
    const std::size_t got = readBytes(data, buffer.data(), buffer.size(), dataPath);
    if (got < buffer.size())
      fail(dataPath, "truncated: time point " + std::to_string(t) + " has " + std::to_string(got) + " of " +
                         std::to_string(buffer.size()) + " voxel bytes");
    Volume v({int(n[0]), int(n[1]), int(n[2])}, type, worldFromVoxel);
    const std::size_t count = std::size_t(perVolume);
    const bool sw = h.swap;
    switch (h.datatype) {
      case 2:
        convertInto<std::uint8_t>(buffer.data(), count, sw, v, slope, inter, true);
        break;
      case 256:
        convertInto<std::int8_t>(buffer.data(), count, sw, v, slope, inter, true);
        break;
      case 4:
        convertInto<std::int16_t>(buffer.data(), count, sw, v, slope, inter, true);
        break;
      case 512:
        convertInto<std::uint16_t>(buffer.data(), count, sw, v, slope, inter, true);
        break;
      case 8:
        convertInto<std::int32_t>(buffer.data(), count, sw, v, slope, inter, true);
        break;
      case 768:
        convertInto<std::uint32_t>(buffer.data(), count, sw, v, slope, inter, true);
        break;
      case 1024:
        convertInto<std::int64_t>(buffer.data(), count, sw, v, slope, inter, true);
        break;
      case 1280:
        convertInto<std::uint64_t>(buffer.data(), count, sw, v, slope, inter, true);
        break;
      case 16:
        convertInto<float>(buffer.data(), count, sw, v, slope, inter, true);
        break;
      case 64:
        convertInto<double>(buffer.data(), count, sw, v, slope, inter, true);
        break;
    }
    if (keepsRescale) {
      v.rescaleSlope = slope;
      v.rescaleIntercept = inter;
    }
    v.metadata.sourcePath = path.string();
    v.metadata.seriesDescription = h.descrip;
    v.metadata.timeIndex = int(t);
    v.metadata.timeCount = int(n[3]);
    if (n[3] > 1 || dt != 0.0) v.metadata.timeValueMs = (h.toffset + double(t) * dt) * tScale;
    v.metadata.warnings = warnings;
    out.push_back(std::move(v));
  }
  return out;
}

// ---- writing ------------------------------------------------------------------------------------

namespace {

template <class T>
void put(unsigned char* p, std::size_t offset, T v) {
  std::memcpy(p + offset, &v, sizeof(T));
}

// Rotation part and spacing of an unsheared affine as a NIfTI quaternion (nifti_mat44_to_quatern).
bool toQuaternion(const dmat4& m, double& qb, double& qc, double& qd, double& qfac, dvec3& spacing) {
  dvec3 c0(m[0]), c1(m[1]), c2(m[2]);
  spacing = dvec3(glm::length(c0), glm::length(c1), glm::length(c2));
  if (spacing.x == 0 || spacing.y == 0 || spacing.z == 0) return false;
  c0 /= spacing.x, c1 /= spacing.y, c2 /= spacing.z;
  if (std::abs(glm::dot(c0, c1)) > 1e-6 || std::abs(glm::dot(c0, c2)) > 1e-6 ||
      std::abs(glm::dot(c1, c2)) > 1e-6)
    return false;
  dmat3 r(c0, c1, c2);
  qfac = 1.0;
  if (glm::determinant(r) < 0) {
    qfac = -1.0;
    r[2] = -r[2];
  }
  // r[col][row]; standard notation R(row, col).
  auto R = [&](int row, int col) { return r[col][row]; };
  double a = R(0, 0) + R(1, 1) + R(2, 2) + 1.0, b, c, d;
  if (a > 0.5) {
    a = 0.5 * std::sqrt(a);
    b = 0.25 * (R(2, 1) - R(1, 2)) / a;
    c = 0.25 * (R(0, 2) - R(2, 0)) / a;
    d = 0.25 * (R(1, 0) - R(0, 1)) / a;
  } else {
    const double xd = 1.0 + R(0, 0) - (R(1, 1) + R(2, 2));
    const double yd = 1.0 + R(1, 1) - (R(0, 0) + R(2, 2));
    const double zd = 1.0 + R(2, 2) - (R(0, 0) + R(1, 1));
    if (xd > 1.0) {
      b = 0.5 * std::sqrt(xd);
      c = 0.25 * (R(0, 1) + R(1, 0)) / b;
      d = 0.25 * (R(0, 2) + R(2, 0)) / b;
      a = 0.25 * (R(2, 1) - R(1, 2)) / b;
    } else if (yd > 1.0) {
      c = 0.5 * std::sqrt(yd);
      b = 0.25 * (R(0, 1) + R(1, 0)) / c;
      d = 0.25 * (R(1, 2) + R(2, 1)) / c;
      a = 0.25 * (R(0, 2) - R(2, 0)) / c;
    } else {
      d = 0.5 * std::sqrt(zd);
      b = 0.25 * (R(0, 2) + R(2, 0)) / d;
      c = 0.25 * (R(1, 2) + R(2, 1)) / d;
      a = 0.25 * (R(1, 0) - R(0, 1)) / d;
    }
    if (a < 0.0) b = -b, c = -c, d = -d;
  }
  qb = b, qc = c, qd = d;
  return true;
}

int niftiDatatype(VoxelType t) {
  switch (t) {
    case VoxelType::UInt8:
      return 2;
    case VoxelType::Int16:
      return 4;
    case VoxelType::UInt16:
      return 512;
    case VoxelType::Float32:
      return 16;
  }
  return 0;
}

struct GzWriter {
  gzFile gz = nullptr;
  FILE* plain = nullptr;
  fs::path path;
  GzWriter(const fs::path& p, bool compress, int level) : path(p) {
    if (compress) {
      const std::string mode = "wb" + std::to_string(std::clamp(level, 1, 9));
      gz = gzopen(p.c_str(), mode.c_str());
    } else {
      plain = std::fopen(p.c_str(), "wb");
    }
    if (!gz && !plain) fail(p, "cannot open for writing");
  }
  void write(const void* data, std::size_t n) {
    const auto* c = static_cast<const unsigned char*>(data);
    while (n > 0) {
      const std::size_t chunk = std::min<std::size_t>(n, 1u << 30);
      const bool ok =
          gz ? gzwrite(gz, c, unsigned(chunk)) == int(chunk) : std::fwrite(c, 1, chunk, plain) == chunk;
      if (!ok) fail(path, "write failed (disk full?)");
      c += chunk;
      n -= chunk;
    }
  }
  void close() {
    const bool ok = gz ? gzclose(gz) == Z_OK : std::fclose(plain) == 0;
    gz = nullptr;
    plain = nullptr;
    if (!ok) fail(path, "write failed on close");
  }
  ~GzWriter() {
    if (gz) gzclose(gz);
    if (plain) std::fclose(plain);
  }
};

}  // namespace

void writeNifti(const Volume& volume, const fs::path& path, const NiftiWriteOptions& options) {
  writeNifti(std::span<const Volume>(&volume, 1), path, options);
}

void writeNifti(std::span<const Volume> vols, const fs::path& path, const NiftiWriteOptions& options) {
  if (vols.empty())
    throw ArgumentError("writeNifti: no volume to write", ErrorContext{path.string(), "", ""});
  if (options.version != 1 && options.version != 2)
    throw ArgumentError("writeNifti: version must be 1 or 2", ErrorContext{path.string(), "", ""});
  const Volume& v0 = vols.front();
  for (const Volume& v : vols)
    if (v.dims() != v0.dims() || v.type() != v0.type() || v.rescaleSlope != v0.rescaleSlope ||
        v.rescaleIntercept != v0.rescaleIntercept || v.worldFromVoxel() != v0.worldFromVoxel())
      throw ArgumentError("writeNifti: time points differ in dims, type, rescale or geometry",
                          ErrorContext{path.string(), "", ""});
  const std::string name = lowerName(path);
  const bool pair = endsWith(name, ".hdr");
  const bool compress = endsWith(name, ".gz");
  if (!pair && !endsWith(name, ".nii") && !endsWith(name, ".nii.gz"))
    throw ArgumentError("writeNifti: file name must end in .nii, .nii.gz or .hdr",
                        ErrorContext{path.string(), "", ""});

  const dmat4 ras = lpsFromRas() * v0.worldFromVoxel();  // the flip is its own inverse
  const glm::ivec3 d = v0.dims();
  const std::int64_t nt = std::int64_t(vols.size());
  double dtMs = 0.0, t0Ms = 0.0;
  bool haveTime = nt > 1;
  for (const Volume& v : vols) haveTime = haveTime && v.metadata.timeValueMs.has_value();
  if (haveTime) {
    t0Ms = *vols[0].metadata.timeValueMs;
    dtMs = (*vols[nt - 1].metadata.timeValueMs - t0Ms) / double(nt - 1);
  }
  double qb = 0, qc = 0, qd = 0, qfac = 1;
  dvec3 spacing = columnLengths(ras);
  const bool rigid = toQuaternion(ras, qb, qc, qd, qfac, spacing);
  const int dtype = niftiDatatype(v0.type());
  const int bpv = int(voxelSize(v0.type()));
  const std::int16_t units = 2 | 16;  // mm, ms

  const std::size_t hdrSize = options.version == 1 ? 348 : 540;
  const std::int64_t voxOffset = pair ? 0 : std::int64_t(hdrSize + 4);
  std::vector<unsigned char> hdr(hdrSize + (pair ? 0 : 4), 0);  // + 4 zero bytes: no extensions
  unsigned char* b = hdr.data();
  const std::array<double, 8> pixdim{rigid ? qfac : 1.0, spacing.x, spacing.y, spacing.z, dtMs, 0, 0, 0};
  const std::array<std::int64_t, 8> dim{nt > 1 ? 4 : 3, d.x, d.y, d.z, nt, 1, 1, 1};
  std::string descrip = v0.metadata.seriesDescription.substr(0, 79);
  if (options.version == 1) {
    for (int i = 1; i < 4; ++i)
      if (dim[i] > 32767) fail(path, "dimension above 32767 needs NIfTI-2 (version = 2)");
    put<std::int32_t>(b, 0, 348);
    for (int i = 0; i < 8; ++i) put<std::int16_t>(b, 40 + 2 * i, std::int16_t(dim[i]));
    put<std::int16_t>(b, 70, std::int16_t(dtype));
    put<std::int16_t>(b, 72, std::int16_t(bpv * 8));
    for (int i = 0; i < 8; ++i) put<float>(b, 76 + 4 * i, float(pixdim[i]));
    put<float>(b, 108, float(voxOffset));
    put<float>(b, 112, float(v0.rescaleSlope));
    put<float>(b, 116, float(v0.rescaleIntercept));
    b[123] = std::uint8_t(units);
    put<float>(b, 136, float(t0Ms));
    std::memcpy(b + 148, descrip.data(), descrip.size());
    put<std::int16_t>(b, 252, std::int16_t(rigid ? 1 : 0));
    put<std::int16_t>(b, 254, 1);
    put<float>(b, 256, float(qb));
    put<float>(b, 260, float(qc));
    put<float>(b, 264, float(qd));
    put<float>(b, 268, float(ras[3][0]));
    put<float>(b, 272, float(ras[3][1]));
    put<float>(b, 276, float(ras[3][2]));
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 4; ++c) put<float>(b, 280 + 16 * r + 4 * c, float(ras[c][r]));
    std::memcpy(b + 344, pair ? "ni1\0" : "n+1\0", 4);
  } else {
    put<std::int32_t>(b, 0, 540);
    std::memcpy(b + 4, pair ? "ni2\0\r\n\032\n" : "n+2\0\r\n\032\n", 8);
    put<std::int16_t>(b, 12, std::int16_t(dtype));
    put<std::int16_t>(b, 14, std::int16_t(bpv * 8));
    for (int i = 0; i < 8; ++i) put<std::int64_t>(b, 16 + 8 * i, dim[i]);
    for (int i = 0; i < 8; ++i) put<double>(b, 104 + 8 * i, pixdim[i]);
    put<std::int64_t>(b, 168, voxOffset);
    put<double>(b, 176, v0.rescaleSlope);
    put<double>(b, 184, v0.rescaleIntercept);
    put<double>(b, 216, t0Ms);
    std::memcpy(b + 240, descrip.data(), descrip.size());
    put<std::int32_t>(b, 344, rigid ? 1 : 0);
    put<std::int32_t>(b, 348, 1);
    put<double>(b, 352, qb);
    put<double>(b, 360, qc);
    put<double>(b, 368, qd);
    put<double>(b, 376, ras[3][0]);
    put<double>(b, 384, ras[3][1]);
    put<double>(b, 392, ras[3][2]);
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 4; ++c) put<double>(b, 400 + 32 * r + 8 * c, ras[c][r]);
    put<std::int32_t>(b, 500, units);
  }
  static_assert(std::endian::native == std::endian::little, "the writer emits little-endian files");

  std::error_code ec;
  if (path.has_parent_path()) fs::create_directories(path.parent_path(), ec);
  {
    GzWriter w(path, compress, options.compressionLevel);
    w.write(hdr.data(), hdr.size());
    if (!pair) {
      for (const Volume& v : vols) w.write(v.rawBytes().data(), v.rawBytes().size());
    }
    w.close();
  }
  if (pair) {
    fs::path img = path;
    std::string s = img.filename().string();
    const std::size_t cut = lowerName(path).rfind(".hdr");
    img.replace_filename(s.substr(0, cut) + ".img" + (compress ? ".gz" : ""));
    GzWriter w(img, compress, options.compressionLevel);
    for (const Volume& v : vols) w.write(v.rawBytes().data(), v.rawBytes().size());
    w.close();
  }
}

}  // namespace vobj::io
