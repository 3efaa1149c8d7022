// NIfTI-1/-2 through nifticlib, the reference C library (Debian's libnifti2: nifti2_io.h reads
// NIfTI-1, NIfTI-2 and their .hdr/.img pairs; znzlib does plain and gzip I/O). Not through ITK
// 5.2's NiftiImageIO, which (checked by experiment on Debian 12's 5.2.1) does not open NIfTI-2 at
// all, keeps only the rotation of the sform (a gantry-tilt shear is lost), converts scaled integer
// data to float, and picks qform over sform when their handedness differs, where nibabel, FSL and
// SPM use the sform. docs/nifti.md has the details and the cases.
//
// nifticlib parses, byte-swaps and locates; this file keeps what VObjects decides on top of it:
// the orientation rule (nibabel's), RAS -> LPS, units, the voxel type mapping, allocation caps
// checked before any voxel buffer exists, and error messages. nifticlib reports failures only on
// stderr, so every header is checked here before nifti_image_read sees it, which also keeps
// nifticlib quiet (debug level 0).
#include "vobj/io/nifti.h"

#include <link.h>
#include <nifti2_io.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <bit>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <memory>
#include <optional>
#include <sstream>
#include <string>

#include "vobj/core/atomic_file.h"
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

struct NimFree {
  void operator()(nifti_image* p) const { nifti_image_free(p); }
};
using NimPtr = std::unique_ptr<nifti_image, NimFree>;
struct CFree {
  void operator()(void* p) const { std::free(p); }
};
struct ZnzClose {
  void operator()(znzptr* f) const { Xznzclose(&f); }
};
using ZnzPtr = std::unique_ptr<znzptr, ZnzClose>;

// ITK's ThirdParty NIFTI (libITKniftiio, NIfTI-1 only) exports the same symbol names as libnifti2
// (nifti_image_read, nifti_image_free, znzopen, ...) with a different nifti_image layout. With
// both in one process, the dynamic linker binds each name to whichever library it met first, and
// a NIfTI-2 struct would be handed to NIfTI-1 code: memory corruption, not an error. io/ therefore
// does not link ITKIONIFTI; this check turns a future link change into a clear error.
bool itkNiftiLoaded() {
  static const bool loaded = [] {
    bool found = false;
    dl_iterate_phdr(
        [](dl_phdr_info* info, std::size_t, void* data) {
          if (info->dlpi_name && std::strstr(info->dlpi_name, "libITKniftiio"))
            *static_cast<bool*>(data) = true;
          return 0;
        },
        &found);
    return found;
  }();
  return loaded;
}

// nifticlib keeps its options in globals: set them once, before the first call.
void initNiftiLib(const fs::path& path) {
  static const bool ready = [] {
    nifti_set_debug_level(0);
    return true;
  }();
  (void)ready;
  if (itkNiftiLoaded())
    fail(path,
         "ITK's NIfTI-1 library (libITKniftiio) is loaded in this process; its symbols clash with "
         "nifticlib's NIfTI-2 API, so NIfTI is refused (do not link ITKIONIFTI with vobj::io)");
}

// ---- header -------------------------------------------------------------------------------------

// What is validated before nifti_image_read is trusted with the file, taken from nifticlib's
// header struct (nifti_1_header or nifti_2_header, byte-swapped by nifticlib).
struct RawHeader {
  int version = 1;
  bool pair = false;  // "ni1" / "ni2": voxels in a separate .img
  std::array<std::int64_t, 8> dim{};
  int datatype = 0;
  int bitpix = 0;
  double voxOffset = 0;
  int intentCode = 0;
  bool sformFinite = true;
  bool qformFinite = true;
};

template <class H>
RawHeader fromHeader(const H& h, int version, const fs::path& path) {
  RawHeader r;
  r.version = version;
  if (version == 1) {
    if (std::memcmp(h.magic, "n+1\0", 4) == 0)
      r.pair = false;
    else if (std::memcmp(h.magic, "ni1\0", 4) == 0)
      r.pair = true;
    else
      fail(path, "no NIfTI-1 magic (\"n+1\" or \"ni1\"): Analyze 7.5 or another format, not supported");
  } else {
    if (std::memcmp(h.magic, "n+2\0\r\n\032\n", 8) == 0)
      r.pair = false;
    else if (std::memcmp(h.magic, "ni2\0\r\n\032\n", 8) == 0)
      r.pair = true;
    else
      fail(path, "no NIfTI-2 magic (\"n+2\" or \"ni2\" with its 4 check bytes)");
  }
  for (int i = 0; i < 8; ++i) r.dim[i] = std::int64_t(h.dim[i]);
  r.datatype = h.datatype;
  r.bitpix = h.bitpix;
  r.voxOffset = double(h.vox_offset);
  r.intentCode = h.intent_code;
  for (int c = 0; c < 4; ++c)
    r.sformFinite = r.sformFinite && std::isfinite(double(h.srow_x[c])) &&
                    std::isfinite(double(h.srow_y[c])) && std::isfinite(double(h.srow_z[c]));
  for (const double q : {double(h.quatern_b), double(h.quatern_c), double(h.quatern_d), double(h.qoffset_x),
                         double(h.qoffset_y), double(h.qoffset_z), double(h.pixdim[0]), double(h.pixdim[1]),
                         double(h.pixdim[2]), double(h.pixdim[3])})
    r.qformFinite = r.qformFinite && std::isfinite(q);
  return r;
}

// The header as nifticlib reads it, or an IoError saying why it is not a NIfTI header.
RawHeader readHeader(const fs::path& path) {
  const std::string name = path.string();
  // nifti_header_version needs the bytes; they also explain a refusal.
  std::array<char, 540> buf{};
  std::size_t got = 0;
  {
    ZnzPtr f(znzopen(name.c_str(), "rb", nifti_is_gzfile(name.c_str())));
    if (!f) fail(path, "cannot open for reading");
    got = znzread(buf.data(), 1, buf.size(), f.get());
    if (got > buf.size()) fail(path, "read error (corrupt gzip stream?)");  // znzread's -1
  }
  const int version = nifti_header_version(buf.data(), got);
  if (version != 1 && version != 2) {
    if (got < 4) fail(path, "file too short for a NIfTI header (" + std::to_string(got) + " bytes)");
    std::uint32_t size;
    std::memcpy(&size, buf.data(), 4);
    const std::uint32_t swapped =
        (size >> 24) | ((size >> 8) & 0xff00u) | ((size << 8) & 0xff0000u) | (size << 24);
    const std::uint32_t hdrSize = (size == 348 || swapped == 348)   ? 348
                                  : (size == 540 || swapped == 540) ? 540
                                                                    : 0;
    if (hdrSize != 0 && got < hdrSize)
      fail(path,
           "truncated NIfTI header (" + std::to_string(got) + " of " + std::to_string(hdrSize) + " bytes)");
    if (hdrSize == 348)
      fail(path, "no NIfTI-1 magic (\"n+1\" or \"ni1\"): Analyze 7.5 or another format, not supported");
    if (hdrSize == 540) fail(path, "no NIfTI-2 magic (\"n+2\" or \"ni2\" with its 4 check bytes)");
    const bool gzipBytes = (unsigned char)buf[0] == 0x1f && (unsigned char)buf[1] == 0x8b;
    fail(path, "not a NIfTI file (sizeof_hdr is " + std::to_string(size) + ", expected 348 or 540)" +
                   (gzipBytes ? "; it holds gzip data but its name does not end in .gz" : ""));
  }
  int swapped = 0;
  if (version == 1) {
    std::unique_ptr<nifti_1_header, CFree> h(nifti_read_n1_hdr(name.c_str(), &swapped, 0));
    if (!h) fail(path, "nifticlib could not read the NIfTI-1 header");
    return fromHeader(*h, 1, path);
  }
  std::unique_ptr<nifti_2_header, CFree> h(nifti_read_n2_hdr(name.c_str(), &swapped, 0));
  if (!h) fail(path, "nifticlib could not read the NIfTI-2 header");
  return fromHeader(*h, 2, path);
}

int bytesPerVoxel(int datatype) {
  switch (datatype) {
    case DT_UINT8:
    case DT_INT8:
      return 1;
    case DT_INT16:
    case DT_UINT16:
      return 2;
    case DT_INT32:
    case DT_UINT32:
    case DT_FLOAT32:
      return 4;
    case DT_FLOAT64:
    case DT_INT64:
    case DT_UINT64:
      return 8;
    default:
      return 0;  // complex, RGB, float128: refused
  }
}

double spatialScaleToMm(int xyzUnits) {
  switch (xyzUnits) {
    case NIFTI_UNITS_METER:
      return 1000.0;
    case NIFTI_UNITS_MICRON:
      return 0.001;
    default:
      return 1.0;  // mm or unknown
  }
}
double timeScaleToMs(int timeUnits) {
  switch (timeUnits) {
    case NIFTI_UNITS_MSEC:
      return 1.0;
    case NIFTI_UNITS_USEC:
      return 0.001;
    default:
      return 1000.0;  // s or unknown
  }
}

dmat4 toGlm(const nifti_dmat44& m) {
  dmat4 g(1.0);
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) g[c][r] = m.m[r][c];
  return g;
}
nifti_dmat44 toNifti(const dmat4& g) {
  nifti_dmat44 m;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) m.m[r][c] = g[c][r];
  return m;
}

// RAS mm from voxel, following the rule in nifti.h. The qform and sform matrices are nifticlib's
// (qto_xyz from the quaternion, sto_xyz from srow_x/y/z); the choice between them is nibabel's.
dmat4 rasFromVoxel(const nifti_image& nim, const RawHeader& h, const fs::path& path,
                   std::vector<std::string>& warnings) {
  const dmat4 qform = toGlm(nim.qto_xyz);
  const bool haveQ = nim.qform_code > 0 && h.qformFinite && isFinite(qform);
  const dmat4 sform = toGlm(nim.sto_xyz);
  bool haveS = false;
  if (nim.sform_code > 0) {
    haveS = h.sformFinite && isFinite(sform);
    if (!haveS) fail(path, "sform (srow_x/y/z) contains non-finite values");
  }
  dmat4 m(1.0);
  if (haveS) {
    m = sform;
    if (haveQ) {
      // Largest distance between the two mappings over the grid's corners.
      double worst = 0;
      for (int corner = 0; corner < 8; ++corner) {
        const dvec3 ijk((corner & 1) ? double(nim.nx - 1) : 0.0, (corner & 2) ? double(nim.ny - 1) : 0.0,
                        (corner & 4) ? double(nim.nz - 1) : 0.0);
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
    if (nim.qform_code > 0) fail(path, "qform/sform contain non-finite values");
    dvec3 d(nim.dx, nim.dy, nim.dz);
    for (int i = 0; i < 3; ++i)
      if (!std::isfinite(d[i]) || d[i] == 0) d[i] = 1.0;
    d = glm::abs(d);
    const dvec3 n(double(nim.nx), double(nim.ny), double(nim.nz));
    m = dmat4(1.0);
    m[0][0] = -d.x;
    m[1][1] = d.y;
    m[2][2] = d.z;
    m[3] = dvec4(d.x * (n.x - 1) / 2, -d.y * (n.y - 1) / 2, -d.z * (n.z - 1) / 2, 1.0);
    warnings.push_back(
        "qform_code and sform_code are 0: orientation unknown, Analyze-style centred grid assumed");
  }
  const double unit = spatialScaleToMm(nim.xyz_units);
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

// Upper bound of the bytes a file can deliver: its size, or for gzip (nifticlib decides by the
// name) its size times deflate's maximum ratio (1032:1). Guards allocations against absurd dims.
std::uintmax_t maxDeliverable(const fs::path& path) {
  std::error_code ec;
  const std::uintmax_t size = fs::file_size(path, ec);
  if (ec) return 0;
  return nifti_is_gzfile(path.c_str()) ? size * 1032 + 1024 : size;
}

// Converts n voxels of nifticlib's (already byte-swapped) Src data into v's type.
template <class Src>
void convertInto(const unsigned char* src, std::size_t n, Volume& v, double slope, double inter) {
  auto load = [&](std::size_t i) {
    Src x;
    std::memcpy(&x, src + i * sizeof(Src), sizeof(Src));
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
      for (std::size_t i = 0; i < n; ++i) out[i] = float(double(load(i)) * slope + inter);
      break;
    }
  }
}

void convert(int datatype, const unsigned char* src, std::size_t n, Volume& v, double slope, double inter) {
  switch (datatype) {
    case DT_INT8:
      return convertInto<std::int8_t>(src, n, v, slope, inter);
    case DT_INT32:
      return convertInto<std::int32_t>(src, n, v, slope, inter);
    case DT_UINT32:
      return convertInto<std::uint32_t>(src, n, v, slope, inter);
    case DT_INT64:
      return convertInto<std::int64_t>(src, n, v, slope, inter);
    case DT_UINT64:
      return convertInto<std::uint64_t>(src, n, v, slope, inter);
    case DT_FLOAT32:
      return convertInto<float>(src, n, v, slope, inter);
    case DT_FLOAT64:
      return convertInto<double>(src, n, v, slope, inter);
    default:
      return;  // uint8, int16, uint16 are read in place
  }
}

// Dimensions per axis (7), checked before nifticlib or VObjects allocates anything from them.
std::array<std::int64_t, 7> checkedDims(const RawHeader& h, const fs::path& path) {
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
      fail(path, "data with more than 4 dimensions (dim[" + std::to_string(i + 1) + "] = " + std::to_string(n[i]) +
                     ", intent " + std::to_string(h.intentCode) + ") is not supported");
  return n;
}

// Everything readNifti decides before it reads a voxel: checked dimensions and type, where the
// voxels are, the geometry and the value mapping.
struct Plan {
  std::array<std::int64_t, 7> n{};
  int datatype = 0;
  std::int64_t perVolume = 0;
  std::uintmax_t volumeBytes = 0;
  std::int64_t offset = 0;  // of the first voxel byte in dataPath
  fs::path dataPath;
  NimPtr nim;
  dmat4 worldFromVoxel{1.0};
  VoxelType type = VoxelType::Float32;
  bool inPlace = false;  // stored type is the voxel type: read straight into the volume
  double slope = 1.0, inter = 0.0;
  std::vector<std::string> warnings;
};

VoxelType voxelTypeOf(int datatype) {
  switch (datatype) {
    case DT_UINT8:
      return VoxelType::UInt8;
    case DT_INT16:
    case DT_INT8:
      return VoxelType::Int16;
    case DT_UINT16:
      return VoxelType::UInt16;
    default:
      return VoxelType::Float32;
  }
}

// Where the voxels are. nifticlib moves a single-file vox_offset below 352 to 348; VObjects
// refuses one inside the header and reads a 0 (left by some writers) as 352 (after the extension
// flag). Sets p.nim, p.dataPath and p.offset; the file must hold every voxel byte.
void locateVoxels(const fs::path& path, const RawHeader& h, Plan& p) {
  const std::int64_t headerBytes = h.version == 1 ? 348 : 540;
  if (!std::isfinite(h.voxOffset) || h.voxOffset < 0)
    fail(path, "vox_offset " + std::to_string(h.voxOffset) + " is negative or not finite");
  if (!h.pair && h.voxOffset < double(headerBytes)) {
    if (h.voxOffset != 0)
      fail(path, "vox_offset " + std::to_string(std::int64_t(h.voxOffset)) + " lies inside the header");
    p.offset = headerBytes + 4;
  }
  if (!h.pair && h.voxOffset > double(maxDeliverable(path)))
    // As a double: a vox_offset of 1e30 has no int64 (the cast was undefined behaviour).
    fail(path, "vox_offset " + (std::ostringstream() << h.voxOffset).str() + " lies beyond the end of the file");
  p.nim.reset(nifti_image_read(path.c_str(), 0));  // 0: the header only
  if (!p.nim) fail(path, "nifticlib could not read the header");
  if (p.nim->nifti_type == NIFTI_FTYPE_ANALYZE || p.nim->nifti_type == NIFTI_FTYPE_ASCII)
    fail(path, "not a NIfTI-1/-2 file (nifticlib sees Analyze or ASCII NIfTI)");
  if (p.offset == 0) p.offset = p.nim->iname_offset;
  if (!p.nim->iname) fail(path, "nifticlib found no image file for this header");
  p.dataPath = p.nim->iname;
  std::error_code ec;
  if (h.pair && !fs::is_regular_file(p.dataPath, ec))
    fail(path, "header names a separate image file, but " + p.dataPath.filename().string() + " is missing");
  std::uintmax_t totalBytes = 0;
  const bool overflows = __builtin_mul_overflow(p.volumeBytes, std::uintmax_t(p.n[3]), &totalBytes);
  const std::uintmax_t deliverable = maxDeliverable(p.dataPath);
  if (overflows || std::uintmax_t(p.offset) > deliverable || totalBytes > deliverable - std::uintmax_t(p.offset))
    fail(p.dataPath, "dimensions " + std::to_string(p.n[0]) + "x" + std::to_string(p.n[1]) + "x" +
                         std::to_string(p.n[2]) + "x" + std::to_string(p.n[3]) + " need " +
                         (overflows ? std::string("over 2^64") : std::to_string(totalBytes)) +
                         " bytes, more than the file holds");
}

Plan plan(const fs::path& path) {
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) fail(path, "no such file");
  initNiftiLib(path);
  const RawHeader h = readHeader(path);
  Plan p;
  p.n = checkedDims(h, path);
  p.datatype = h.datatype;
  const int bpv = bytesPerVoxel(h.datatype);
  if (bpv == 0)
    fail(path, "unsupported NIfTI datatype " + std::to_string(h.datatype) + " (" + nifti_datatype_string(h.datatype) +
                   ")");
  if (h.bitpix != 0 && h.bitpix != bpv * 8)
    fail(path, "bitpix " + std::to_string(h.bitpix) + " does not match datatype " + std::to_string(h.datatype));
  // Each dim[] may be up to 2^31 - 1: their product is checked as it grows, never overflowed
  // (tests/fuzz/regressions/nifti/dims_product_overflows_int64).
  p.perVolume = 1;
  for (int i = 0; i < 3; ++i)
    if (__builtin_mul_overflow(p.perVolume, p.n[i], &p.perVolume) || p.perVolume > Volume::maxVoxels)
      fail(path, "volume of " + std::to_string(p.n[0]) + " x " + std::to_string(p.n[1]) + " x " + std::to_string(p.n[2]) +
                     " voxels is too large (at most " + std::to_string(Volume::maxVoxels) + ")");
  p.volumeBytes = std::uintmax_t(p.perVolume) * std::uintmax_t(bpv);
  locateVoxels(path, h, p);

  p.worldFromVoxel = lpsFromRas() * rasFromVoxel(*p.nim, h, path, p.warnings);
  if (!isFinite(p.worldFromVoxel)) fail(path, "orientation contains non-finite values");
  try {
    (void)invertAffine(p.worldFromVoxel, "worldFromVoxel");
  } catch (const GeometryError& e) {
    fail(path, std::string("orientation cannot be used: ") + e.what());
  }
  const double sclSlope = p.nim->scl_slope, sclInter = p.nim->scl_inter;
  const bool scaled = std::isfinite(sclSlope) && sclSlope != 0.0 && std::isfinite(sclInter) &&
                      !(sclSlope == 1.0 && sclInter == 0.0);
  p.slope = scaled ? sclSlope : 1.0;
  p.inter = scaled ? sclInter : 0.0;
  p.type = voxelTypeOf(h.datatype);
  p.inPlace = h.datatype == DT_UINT8 || h.datatype == DT_INT16 || h.datatype == DT_UINT16;
  return p;
}

// Metadata of time point t, as every reader of the plan reports it.
VolumeMetadata metadataOf(const Plan& p, const fs::path& path, std::int64_t t) {
  VolumeMetadata m;
  m.sourcePath = path.string();
  m.seriesDescription = std::string(p.nim->descrip, strnlen(p.nim->descrip, sizeof p.nim->descrip));
  m.timeIndex = int(t);
  m.timeCount = int(p.n[3]);
  const double dt = std::isfinite(p.nim->dt) ? p.nim->dt : 0.0;
  const double toffset = std::isfinite(p.nim->toffset) ? p.nim->toffset : 0.0;
  if (p.n[3] > 1 || dt != 0.0) m.timeValueMs = (toffset + double(t) * dt) * timeScaleToMs(p.nim->time_units);
  m.warnings = p.warnings;
  return m;
}

// Time point t as both readers describe it. Float32 volumes hold physical values (slope 1).
NiftiVolumeInfo infoOf(const Plan& p, const fs::path& path, std::int64_t t) {
  NiftiVolumeInfo v;
  v.dims = glm::ivec3(int(p.n[0]), int(p.n[1]), int(p.n[2]));
  v.type = p.type;
  v.worldFromVoxel = p.worldFromVoxel;
  if (p.type != VoxelType::Float32) {
    v.rescaleSlope = p.slope;
    v.rescaleIntercept = p.inter;
  }
  v.metadata = metadataOf(p, path, t);
  return v;
}

}  // namespace

std::vector<NiftiVolumeInfo> readNiftiInfo(const fs::path& path) {
  const Plan p = plan(path);
  std::vector<NiftiVolumeInfo> out;
  for (std::int64_t t = 0; t < p.n[3]; ++t) out.push_back(infoOf(p, path, t));
  return out;
}

namespace {
std::atomic<std::uint64_t> timePointsRead{0};
// Every time point of the file, or only time point `only`.
std::vector<Volume> readNiftiFile(const fs::path& path, std::optional<int> only);
}  // namespace

std::uint64_t niftiTimePointsRead() { return timePointsRead.load(std::memory_order_relaxed); }

std::vector<Volume> readNifti(const fs::path& path) {
  try {
    return readNiftiFile(path, std::nullopt);
  } catch (const std::bad_alloc&) {
    fail(path, "not enough memory for the volume its header describes");
  }
}

Volume readNifti(const fs::path& path, int timeIndex) {
  try {
    return std::move(readNiftiFile(path, timeIndex).front());
  } catch (const std::bad_alloc&) {
    fail(path, "not enough memory for the volume its header describes");
  }
}

namespace {
std::vector<Volume> readNiftiFile(const fs::path& path, std::optional<int> only) {
  const Plan p = plan(path);
  if (only && (*only < 0 || *only >= p.n[3]))
    throw ArgumentError("time index " + std::to_string(*only) + " outside [0, " + std::to_string(p.n[3]) + ")",
                        ErrorContext{path.string()});
  const std::int64_t first = only ? *only : 0, last = only ? *only + 1 : p.n[3];
  const bool swap = p.nim->swapsize > 1 && p.nim->byteorder != nifti_short_order();
  // Voxels: znzlib streams them one time point at a time; nifticlib's swap fixes the byte order.
  // (nifti_image_load would hold all time points twice, and its nifti_read_buffer replaces NaN
  // and Inf floats by 0, where nibabel keeps them.)
  ZnzPtr data(znzopen(p.dataPath.c_str(), "rb", nifti_is_gzfile(p.dataPath.c_str())));
  if (!data) fail(p.dataPath, "cannot open for reading");
  const std::uintmax_t start = std::uintmax_t(p.offset) + std::uintmax_t(first) * p.volumeBytes;
  if (start > 0 && znzseek(data.get(), znz_off_t(start), SEEK_SET) < 0)
    fail(p.dataPath, "cannot seek to the voxels of time point " + std::to_string(first) + " (byte " +
                         std::to_string(start) + ")");
  std::vector<Volume> out;
  out.reserve(std::size_t(last - first));
  std::vector<unsigned char> buffer(p.inPlace ? 0 : p.volumeBytes);
  for (std::int64_t t = first; t < last; ++t) {
    NiftiVolumeInfo info = infoOf(p, path, t);
    Volume v(info.dims, info.type, info.worldFromVoxel, VoxelInit::Uninitialized);  // every byte read below
    void* dst = p.inPlace ? static_cast<void*>(v.rawBytes().data()) : buffer.data();
    const std::size_t got = znzread(dst, 1, p.volumeBytes, data.get());
    if (got > p.volumeBytes) fail(p.dataPath, "read error (corrupt gzip stream?)");  // znzread's -1
    if (got < p.volumeBytes)
      fail(p.dataPath, "truncated: time point " + std::to_string(t) + " has " + std::to_string(got) + " of " +
                           std::to_string(p.volumeBytes) + " voxel bytes");
    if (swap) nifti_swap_Nbytes(p.perVolume, p.nim->swapsize, dst);
    if (!p.inPlace) convert(p.datatype, buffer.data(), std::size_t(p.perVolume), v, p.slope, p.inter);
    v.rescaleSlope = info.rescaleSlope;
    v.rescaleIntercept = info.rescaleIntercept;
    v.metadata = std::move(info.metadata);
    out.push_back(std::move(v));
    timePointsRead.fetch_add(1, std::memory_order_relaxed);
  }
  return out;
}
}  // namespace

// ---- writing ------------------------------------------------------------------------------------

namespace {

int niftiDatatype(VoxelType t) {
  switch (t) {
    case VoxelType::UInt8:
      return DT_UINT8;
    case VoxelType::Int16:
      return DT_INT16;
    case VoxelType::UInt16:
      return DT_UINT16;
    case VoxelType::Float32:
      return DT_FLOAT32;
  }
  return 0;
}

// Writes through znzlib to `tmp` (gzip when the target's name says so, as nifticlib decides) and
// notices every failed write; errors name the target.
class ZnzWriter {
 public:
  ZnzWriter(const fs::path& path, const fs::path& tmp, const std::string& mode) : path_(path) {
    file_.reset(znzopen(tmp.c_str(), mode.c_str(), nifti_is_gzfile(path.c_str())));
    if (!file_) fail(path, "cannot open for writing");
  }
  void write(const void* data, std::size_t n) {
    if (n > 0 && znzwrite(data, 1, n, file_.get()) != n) fail(path_, "write failed (disk full?)");
  }
  void close() {
    znzFile f = file_.release();
    if (Xznzclose(&f) != 0) fail(path_, "write failed on close");
  }

 private:
  fs::path path_;
  ZnzPtr file_;
};

}  // namespace

void writeNifti(const Volume& volume, const fs::path& path, const NiftiWriteOptions& options) {
  writeNifti(std::span<const Volume>(&volume, 1), path, options);
}

namespace {

// The affine goes to the sform exactly; the qform holds it only when nifticlib's quaternion
// (nearest rotation, spacing, qfac) reproduces it, i.e. when there is no shear. pixdim[1..3] are
// the spacing.
void setOrientation(nifti_image& im, const dmat4& ras) {
  const nifti_dmat44 sto = toNifti(ras);
  im.sform_code = NIFTI_XFORM_SCANNER_ANAT;
  im.sto_xyz = sto;
  im.sto_ijk = nifti_dmat44_inverse(sto);
  double qb, qc, qd, qx, qy, qz, dx, dy, dz, qfac;
  nifti_dmat44_to_quatern(sto, &qb, &qc, &qd, &qx, &qy, &qz, &dx, &dy, &dz, &qfac);
  const dmat4 q = toGlm(nifti_quatern_to_dmat44(qb, qc, qd, qx, qy, qz, dx, dy, dz, qfac));
  const dvec3 spacing = columnLengths(ras);
  bool rigid = true;
  for (int c = 0; c < 3; ++c)
    for (int r = 0; r < 3; ++r)
      rigid = rigid && std::abs(q[c][r] - ras[c][r]) <= 1e-6 * std::max(1.0, spacing[c]);
  if (rigid) {
    im.qform_code = NIFTI_XFORM_SCANNER_ANAT;
    im.quatern_b = qb, im.quatern_c = qc, im.quatern_d = qd;
    im.qoffset_x = qx, im.qoffset_y = qy, im.qoffset_z = qz;
    im.qfac = qfac;
    im.qto_xyz = toNifti(q);
    im.qto_ijk = nifti_dmat44_inverse(im.qto_xyz);
  } else {
    im.qform_code = NIFTI_XFORM_UNKNOWN;
    im.qfac = 1.0;
  }
  im.dx = im.pixdim[1] = spacing.x;
  im.dy = im.pixdim[2] = spacing.y;
  im.dz = im.pixdim[3] = spacing.z;
}

}  // namespace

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
  initNiftiLib(path);

  const dmat4 ras = lpsFromRas() * v0.worldFromVoxel();  // the flip is its own inverse
  const glm::ivec3 d = v0.dims();
  const std::int64_t nt = std::int64_t(vols.size());
  if (options.version == 1 && (d.x > 32767 || d.y > 32767 || d.z > 32767 || nt > 32767))
    fail(path, "dimension above 32767 needs NIfTI-2 (version = 2)");
  // NIfTI-1 stores the sform in float: an element beyond float's range becomes infinity, a tiny
  // spacing zero, and the file is one no reader (this one included) accepts. Found by fuzzing the
  // round trip (tests/fuzz/regressions/nifti).
  if (options.version == 1) {
    dmat4 asFloat = ras;
    for (int c = 0; c < 4; ++c)
      for (int r = 0; r < 3; ++r) asFloat[c][r] = double(float(ras[c][r]));
    try {
      (void)invertAffine(asFloat, "the orientation in NIfTI-1's float precision");
    } catch (const GeometryError& e) {
      fail(path, e.message() + ": write NIfTI-2 (version = 2)");
    }
  }
  double dtMs = 0.0, t0Ms = 0.0;
  bool haveTime = nt > 1;
  for (const Volume& v : vols) haveTime = haveTime && v.metadata.timeValueMs.has_value();
  if (haveTime) {
    t0Ms = *vols[0].metadata.timeValueMs;
    dtMs = (*vols[nt - 1].metadata.timeValueMs - t0Ms) / double(nt - 1);
  }

  const std::int64_t dims[8] = {nt > 1 ? 4 : 3, d.x, d.y, d.z, nt, 1, 1, 1};
  NimPtr nim(nifti_make_new_nim(dims, niftiDatatype(v0.type()), 0));
  if (!nim) fail(path, "nifticlib could not make an image header");
  nim->nifti_type = options.version == 1 ? (pair ? NIFTI_FTYPE_NIFTI1_2 : NIFTI_FTYPE_NIFTI1_1)
                                         : (pair ? NIFTI_FTYPE_NIFTI2_2 : NIFTI_FTYPE_NIFTI2_1);
  fs::path imgPath = path;
  if (pair) {
    const std::size_t cut = name.rfind(".hdr");
    imgPath.replace_filename(path.filename().string().substr(0, cut) + ".img");
  }

  setOrientation(*nim, ras);
  nim->dt = nim->pixdim[4] = dtMs;
  nim->toffset = t0Ms;
  nim->xyz_units = NIFTI_UNITS_MM;
  nim->time_units = NIFTI_UNITS_MSEC;
  nim->scl_slope = v0.rescaleSlope;
  nim->scl_inter = v0.rescaleIntercept;
  std::memset(nim->descrip, 0, sizeof nim->descrip);
  std::strncpy(nim->descrip, v0.metadata.seriesDescription.c_str(), sizeof nim->descrip - 1);
  nim->byteorder = nifti_short_order();
  static_assert(std::endian::native == std::endian::little, "the writer emits little-endian files");

  // nifticlib turns the image into its header struct (float or double fields, xyzt_units,
  // pixdim[0] = qfac, magic). Debian's nifticlib 3.0.1 cannot write NIfTI-2 itself
  // (nifti_image_write puts a NIfTI-1 header on an "ni2" pair and overwrites an "n+2" file's header
  // with its voxels), and its nifti_convert_nim2n2hdr leaves the 4 check bytes of the NIfTI-2 magic
  // zero: so the header is written here with znzlib, the check bytes added, vox_offset set.
  constexpr char kExtensionFlag[4] = {0, 0, 0, 0};  // no extensions
  nifti_1_header h1{};
  nifti_2_header h2{};
  const void* header = nullptr;
  std::size_t headerSize = 0;
  nim->iname_offset = pair ? 0 : (options.version == 1 ? 352 : 544);
  if (options.version == 1) {
    if (nifti_convert_nim2n1hdr(nim.get(), &h1) != 0) fail(path, "nifticlib could not make a NIfTI-1 header");
    header = &h1;
    headerSize = sizeof h1;
  } else {
    if (nifti_convert_nim2n2hdr(nim.get(), &h2) != 0) fail(path, "nifticlib could not make a NIfTI-2 header");
    std::memcpy(h2.magic + 4, "\r\n\032\n", 4);
    h2.vox_offset = nim->iname_offset;
    header = &h2;
    headerSize = sizeof h2;
  }
  static_assert(sizeof(nifti_1_header) == 348 && sizeof(nifti_2_header) == 540);

  std::error_code ec;
  if (path.has_parent_path()) fs::create_directories(path.parent_path(), ec);
  const std::string mode =
      compress ? "wb" + std::to_string(std::clamp(options.compressionLevel, 1, 9)) : "wb";
  // Each file replaces its previous version only once complete (writeFileAtomically); a pair
  // writes the image first, so a header never describes voxels that are not there yet.
  const auto writeVoxels = [&](ZnzWriter& w) {
    for (const Volume& v : vols) w.write(v.rawBytes().data(), v.rawBytes().size());
  };
  if (pair)
    writeFileAtomically(imgPath, [&](const fs::path& tmp) {
      ZnzWriter img(imgPath, tmp, mode);
      writeVoxels(img);
      img.close();
    });
  writeFileAtomically(path, [&](const fs::path& tmp) {
    ZnzWriter w(path, tmp, mode);
    w.write(header, headerSize);
    w.write(kExtensionFlag, sizeof kExtensionFlag);
    if (!pair) writeVoxels(w);
    w.close();
  });
}

}  // namespace vobj::io
