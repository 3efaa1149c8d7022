// Series assembly (groupDicom) from fuzzed slice headers: files of a few series, stacks, frames,
// orientations, positions, spacings and time keys, each inside what readDicomHeader accepts
// (orthonormal orientation within 1e-3, positions within 10 km, spacing up to 100 m). Oracle: a
// typed error, or plans whose geometry has orthonormal row and column directions, positive finite
// spacing, an invertible matrix, slices that point at real frames, and every source slice within
// tolerance of where the matrix puts it unless a warning says it is not.
#include <glm/gtc/matrix_transform.hpp>

#include <cmath>

#include "fuzz_support.h"
#include "vobj/core/error.h"
#include "vobj/io/dicom.h"

namespace {

using vobj::dvec3;

std::array<double, 6> orientation(vobj::fuzz::Bytes& b) {
  // Mostly axis-aligned (quarter turns), sometimes any angle, plus writer round-off.
  auto angle = [&] { return b.flag() ? b.range(0, 3) * M_PI / 2 : b.between(-M_PI, M_PI); };
  glm::dmat4 rot = glm::rotate(glm::dmat4(1.0), angle(), dvec3(0, 0, 1));
  rot = glm::rotate(rot, angle(), dvec3(0, 1, 0));
  rot = glm::rotate(rot, angle(), dvec3(1, 0, 0));
  std::array<double, 6> o{};
  for (int i = 0; i < 3; ++i) {
    o[std::size_t(i)] = rot[0][i] + b.between(-1e-4, 1e-4) * b.flag();
    o[std::size_t(3 + i)] = rot[1][i] + b.between(-1e-4, 1e-4) * b.flag();
  }
  return o;
}

double position(vobj::fuzz::Bytes& b, double regular) {
  switch (b.range(0, 7)) {
    case 0: return b.between(-1e7, 1e7);
    case 1: return regular + b.between(-1.0, 1.0);
    case 2: return regular + b.between(-1e-3, 1e-3);
    default: return regular;
  }
}

vobj::io::DicomScan makeScan(vobj::fuzz::Bytes& b) {
  vobj::io::DicomScan scan;
  const int nFiles = b.range(1, 24);
  const double step = b.flag() ? b.range(1, 8) * 0.5 : b.between(1e-3, 50.0);
  const std::array<double, 6> common = orientation(b);
  const dvec3 origin(b.between(-500, 500), b.between(-500, 500), b.between(-500, 500));
  for (int i = 0; i < nFiles; ++i) {
    vobj::io::DicomFile f;
    f.path = "/fuzz/" + std::to_string(i) + ".dcm";
    f.fileSize = 4096;
    f.transferSyntaxUid = "1.2.840.10008.1.2.1";
    f.sopClassUid = "1.2.840.10008.5.1.4.1.1.2";
    f.sopInstanceUid = "1.2.3." + std::to_string(b.range(0, nFiles + 2));
    f.studyUid = "1.3." + std::to_string(b.range(0, 1));
    f.seriesUid = "1.4." + std::to_string(b.range(0, 2));
    f.frameOfReferenceUid = "1.5." + std::to_string(b.range(0, 1));
    static const char* modalities[] = {"CT", "MR", "PT"};
    f.modality = modalities[b.range(0, 2)];
    f.photometric = "MONOCHROME2";
    f.rows = b.range(1, 3);
    f.columns = b.range(1, 3);
    f.numberOfFrames = b.range(1, 3);
    f.bitsAllocated = 16, f.bitsStored = 12, f.highBit = 11;
    if (b.range(0, 7) == 0) f.cardiacNumberOfImages = b.range(0, 30);
    const std::array<double, 6> o = b.range(0, 3) == 0 ? orientation(b) : common;
    const dvec3 r(o[0], o[1], o[2]), c(o[3], o[4], o[5]);
    const dvec3 n = glm::normalize(glm::cross(r, c));
    for (int k = 0; k < f.numberOfFrames; ++k) {
      vobj::io::DicomFrame fr;
      fr.index = k;
      if (b.range(0, 15) != 0) fr.orientation = o;
      const dvec3 regular = origin + n * (step * b.range(-4, 40));
      if (b.range(0, 15) != 0)
        fr.position = dvec3(position(b, regular.x), position(b, regular.y), position(b, regular.z));
      if (b.range(0, 15) != 0) fr.pixelSpacing = std::array<double, 2>{b.between(1e-3, 10.0), b.between(1e-3, 10.0)};
      if (b.flag()) fr.sliceThickness = b.between(-1.0, 20.0);
      if (b.range(0, 3) == 0) fr.rescaleSlope = b.between(0.1, 10.0);
      if (b.range(0, 3) == 0) fr.rescaleIntercept = b.between(-2000, 2000);
      if (b.range(0, 3) == 0) fr.triggerTimeMs = b.range(0, 10) * 50.0;
      if (b.range(0, 3) == 0) fr.temporalPosition = b.range(0, 5);
      if (b.range(0, 5) == 0) fr.cardiacPhasePercent = b.range(0, 10) * 10.0;
      if (b.range(0, 5) == 0) fr.acquisitionTimeS = b.range(0, 10) * 2.5;
      if (b.flag()) fr.instanceNumber = b.range(-2, 50);
      f.frames.push_back(fr);
    }
    scan.files.push_back(std::move(f));
  }
  return scan;
}

void checkPlan(const vobj::io::DicomScan& scan, const vobj::io::DicomVolumePlan& p) {
  VOBJ_FUZZ_CHECK(p.dims.x > 0 && p.dims.y > 0 && p.dims.z > 0, "positive dims");
  VOBJ_FUZZ_CHECK(!p.slices.empty(), "a plan has slices");
  const bool resampled = !p.resampleAt.empty();
  VOBJ_FUZZ_CHECK(std::size_t(p.dims.z) == (resampled ? p.resampleAt.size() : p.slices.size()),
                  "one output slice per source slice, or per resampling position");
  VOBJ_FUZZ_CHECK(std::int64_t(p.dims.z) <= 4 * std::int64_t(p.slices.size()) + 64,
                  "resampling does not invent many more slices than the series has");
  for (double at : p.resampleAt)
    VOBJ_FUZZ_CHECK(std::isfinite(at) && at >= 0.0 && at <= double(p.slices.size() - 1), "resampling inside the stack");
  const glm::dmat4& m = p.worldFromVoxel;
  for (int c = 0; c < 4; ++c)
    for (int r = 0; r < 4; ++r) VOBJ_FUZZ_CHECK(std::isfinite(m[c][r]), "finite matrix");
  const dvec3 a(m[0]), bb(m[1]), s(m[2]);
  const double la = glm::length(a), lb = glm::length(bb), ls = glm::length(s);
  VOBJ_FUZZ_CHECK(la > 0.0 && lb > 0.0 && ls > 0.0, "positive spacing");
  VOBJ_FUZZ_CHECK(std::abs(glm::dot(a / la, bb / lb)) < 3e-3, "orthogonal row and column directions");
  VOBJ_FUZZ_CHECK(std::abs(glm::determinant(glm::dmat3(m))) > 0.0, "invertible");
  for (const auto& ref : p.slices) {
    VOBJ_FUZZ_CHECK(ref.file >= 0 && std::size_t(ref.file) < scan.files.size(), "slice names a file");
    const auto& f = scan.files[std::size_t(ref.file)];
    VOBJ_FUZZ_CHECK(ref.frame >= 0 && std::size_t(ref.frame) < f.frames.size(), "slice names a frame");
    VOBJ_FUZZ_CHECK(f.rows == p.dims.y && f.columns == p.dims.x, "slice has the plan's grid");
  }
  if (resampled || p.slices.size() < 2 || !p.metadata.warnings.empty()) return;  // flagged
  for (std::size_t k = 0; k < p.slices.size(); ++k) {
    const auto& fr = scan.files[std::size_t(p.slices[k].file)].frames[std::size_t(p.slices[k].frame)];
    if (!fr.position) continue;
    const dvec3 expect = dvec3(m * glm::dvec4(0, 0, double(k), 1));
    const double off = glm::length(*fr.position - expect);
    // The tolerances of groupDicom: 5 % of the pixel size off the line, 1 % of the step along it.
    VOBJ_FUZZ_CHECK(off <= 0.05 * std::min(la, lb) + 0.02 * ls + 0.02 + 1e-9 * glm::length(expect),
                    "an unflagged slice lies where the matrix puts it");
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  vobj::fuzz::Bytes b(data, size);
  vobj::io::DicomScan scan = makeScan(b);
  try {
    const std::vector<vobj::io::DicomSeries> series = vobj::io::groupDicom(scan);
    for (const auto& s : series)
      for (const auto& plan : s.volumes) checkPlan(scan, plan);
  } catch (const vobj::Error&) {
  }
  return 0;
}
