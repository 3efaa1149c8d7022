// vobj-phantoms: writes the synthetic sample studies as real DICOM series (see README.md here):
// a contrast CT torso with its label volume, a matching FDG PET in the same Frame of Reference and
// a 10-phase ECG-gated cardiac CT. Everything is analytic (ellipsoids, tubes, superellipses) plus
// hash-based noise, so every run writes the same bytes whatever the thread count.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include "vobj/core/error.h"
#include "vobj/core/parallel.h"
#include "vobj/core/volume.h"
#include "vobj/io/dicom.h"
#include "vobj/io/dicom_seg.h"
#include "vobj/io/dicom_writer.h"
#include "vobj/io/load.h"
#include "vobj/io/nifti.h"
#include "vobj/render/phantoms/torso_phantom.h"

namespace fs = std::filesystem;
using namespace vobj;

namespace {

// ---- patient model: the torso phantom of vobj/render/phantoms/torso_phantom.h ----------------------------
using render::synth::kTorsoZ0;
using render::synth::LeftVentricle;
using render::synth::Tissue;
constexpr double kZ0 = kTorsoZ0;

Tissue torso(const dvec3& p, const LeftVentricle* lv) { return render::synth::torsoTissue(p, lv); }
using render::synth::withVentricle;

// Deterministic noise: a hash of the voxel index, approximately Gaussian (sum of 4 uniforms).
inline std::uint64_t hash64(std::uint64_t x) {
  x ^= x >> 33;
  x *= 0xff51afd7ed558ccdull;
  x ^= x >> 33;
  x *= 0xc4ceb9fe1a85ec53ull;
  return x ^ (x >> 33);
}
inline double gaussNoise(std::uint64_t key) {
  const std::uint64_t h = hash64(key);
  double s = 0;
  for (int i = 0; i < 4; ++i) s += double((h >> (16 * i)) & 0xffff) / 65535.0;
  return (s - 2.0) * std::sqrt(3.0);  // unit variance
}
inline std::uint64_t voxelKey(std::uint64_t seed, int i, int j, int k) {
  return seed * 0x9e3779b97f4a7c15ull ^ (std::uint64_t(k) << 42) ^ (std::uint64_t(j) << 21) ^
         std::uint64_t(i);
}

// Axial grid centred on (cx, cy) in x/y, slices upward from zFirst.
dmat4 axialGrid(int n, double pixel, double thickness, double cx, double cy, double zFirst) {
  dmat4 m = scaling({pixel, pixel, thickness});
  m[3] = dvec4(cx - pixel * (n - 1) / 2.0, cy - pixel * (n - 1) / 2.0, zFirst, 1.0);
  return m;
}

// A volume on the torso's axial grid (centred on x 0, y 10, slices upward from kZ0 + 2): n x n
// pixels of `pixel` mm, nz slices `thick` mm apart.
Volume torsoGridVolume(int n, int nz, double pixel, double thick, VoxelType type, const std::string& modality,
                       const std::string& description) {
  Volume v({n, n, nz}, type, axialGrid(n, pixel, thick, 0, 10, kZ0 + 2));
  v.metadata.modality = modality;
  v.metadata.seriesDescription = description;
  return v;
}

struct Timer {
  std::chrono::steady_clock::time_point t0 = std::chrono::steady_clock::now();
  double seconds() const {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  }
};

// Common study parameters: CT, PET and cardiac share the study and the Frame of Reference.
io::DicomSeriesParams studyParams() {
  io::DicomSeriesParams p;
  p.uidSeed = "vobj-phantom-torso-v1";
  p.patientName = "VObjects^Torso Phantom";
  p.patientId = "VOBJ-PHANTOM-1";
  p.patientSex = "M";
  p.patientBirthDate = "19650312";
  p.patientWeightKg = 75.0;
  p.patientSizeM = 1.78;
  p.studyDate = "20240115";
  p.studyTime = "075000";
  p.studyDescription = "VObjects phantom: CT, FDG PET, cardiac CT";
  return p;
}

// One series of the study.
io::DicomSeriesParams seriesParams(const char* modality, int number, const char* time, const char* bodyPart,
                                   double windowCenter, double windowWidth) {
  io::DicomSeriesParams p = studyParams();
  p.modality = modality;
  p.seriesNumber = number;
  p.seriesTime = time;
  p.bodyPartExamined = bodyPart;
  p.windowCenter = windowCenter;
  p.windowWidth = windowWidth;
  return p;
}

// PET timing: 370 MBq at 07:00:00, PET series at 08:00:00 (60 min uptake).
constexpr double kDoseBq = 370e6, kHalfLifeS = 6586.2, kUptakeS = 3600, kWeightKg = 75;
double bqmlPerSuv() {
  return kDoseBq * std::exp2(-kUptakeS / kHalfLifeS) / (kWeightKg * 1000.0);
}

// ct_seg.dcm: four organs of the CT's labels as a DICOM Segmentation of the CT series (one
// frame per organ and slice it appears on), Segment Numbers 1-4; each description names its
// label in ct_labels.nii.gz.
void writeCtSeg(const Volume& labels, const std::vector<fs::path>& ctFiles, const fs::path& out) {
  Timer timer;
  struct Organ {
    int label;
    const char* name;
    const char* code;  // SNOMED CT
  };
  const Organ organs[] = {{2, "Lungs", "SCT:39607008"},
                          {3, "Heart", "SCT:80891009"},
                          {4, "Liver", "SCT:10200004"},
                          {5, "Kidneys", "SCT:64033007"}};
  std::vector<int> values;
  std::vector<io::DicomSegment> segments;
  for (const Organ& o : organs) {
    io::DicomSegment s;
    s.label = o.name;
    s.description = std::string(o.name) + ", label " + std::to_string(o.label) + " of ct_labels.nii.gz";
    s.algorithmType = "AUTOMATIC";
    s.category = "Anatomical Structure";
    s.categoryCode = "SCT:123037004";
    s.type = o.name;
    s.typeCode = o.code;
    values.push_back(o.label);
    segments.push_back(std::move(s));
  }
  io::writeDicomSegFromLabels(labels, values, std::move(segments), ctFiles, out / "ct_seg.dcm",
                              "vobj-phantom-torso-v1/ct-seg");
  std::printf("vobj-phantoms: CT segmentation ct_seg.dcm (lungs, heart, liver, kidneys): %.2f s\n",
              timer.seconds());
}

void writeCt(const fs::path& out) {
  Timer timer;
  const int n = 512, nz = 110;
  const double pixel = 0.78125, thick = 3.2;
  Volume ct = torsoGridVolume(n, nz, pixel, thick, VoxelType::UInt16, "CT", "Phantom CT torso, contrast");
  ct.rescaleIntercept = -1024;
  Volume labels({n, n, nz}, VoxelType::UInt8, ct.worldFromVoxel());
  const LeftVentricle lv = LeftVentricle::atPhase(0.0);
  auto hu = ct.voxels<std::uint16_t>();
  auto lab = labels.voxels<std::uint8_t>();
  parallelFor(0, nz, [&](std::int64_t k) {
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i) {
        const dvec3 p = ct.worldPosition(dvec3(i, j, double(k)));
        const Tissue t = torso(p, &lv);
        const double noise = t.label == render::synth::kTorsoAir ? 4 : 12;
        const double v = t.hu + noise * gaussNoise(voxelKey(1, i, j, int(k)));
        const std::size_t idx = ct.index(i, j, int(k));
        hu[idx] = std::uint16_t(std::clamp(std::nearbyint(v + 1024), 0.0, 4095.0));
        lab[idx] = std::uint8_t(t.label);
      }
  });
  const double tModel = timer.seconds();
  const std::vector<fs::path> files =
      writeDicomSeries(ct, out / "ct", seriesParams("CT", 2, "075500", "CHEST", 40, 400));
  labels.metadata.seriesDescription =
      "labels: 0 bg 1 body 2 lungs 3 heart 4 liver 5 kidneys 6 vessels 7 bone";
  io::writeNifti(labels, out / "ct_labels.nii.gz");
  writeCtSeg(labels, files, out);
  std::printf("vobj-phantoms: CT %dx%dx%d (%.4g x %.4g x %.4g mm), labels: model %.2f s, total %.2f s\n", n,
              n, nz, pixel, pixel, thick, tModel, timer.seconds());
}

// The CT's files in slice order (writeDicomSeries names them by instance, slice 0 first).
std::vector<fs::path> ctFiles(const fs::path& out) {
  std::vector<fs::path> files;
  for (const auto& e : fs::directory_iterator(out / "ct"))
    if (e.path().extension() == ".dcm") files.push_back(e.path());
  std::sort(files.begin(), files.end());
  return files;
}

// The SEG is written alone from files already there (--only seg), so that sample data written
// before it existed gains it without writing the phantoms again.
void writeCtSegFromFiles(const fs::path& out) {
  const Volume labels = io::loadOne(out / "ct_labels.nii.gz");
  writeCtSeg(labels, ctFiles(out), out);
}

void writePet(const fs::path& out) {
  Timer timer;
  const int n = 128, nz = 88;
  const double pixel = 4.0, thick = 4.0;
  Volume pet = torsoGridVolume(n, nz, pixel, thick, VoxelType::Float32, "PT",
                               "Phantom FDG PET, attenuation corrected");
  const LeftVentricle lv = LeftVentricle::atPhase(0.3);  // time-averaged heart
  const double scale = bqmlPerSuv();
  auto vals = pet.voxels<float>();
  parallelFor(0, nz, [&](std::int64_t k) {
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i) {
        // 2x2x2 samples per voxel: partial volume like a real PET voxel.
        double suv = 0;
        for (int s = 0; s < 8; ++s) {
          const dvec3 d((s & 1) ? 0.25 : -0.25, (s & 2) ? 0.25 : -0.25, (s & 4) ? 0.25 : -0.25);
          suv += torso(pet.worldPosition(dvec3(i, j, double(k)) + d), &lv).suv;
        }
        suv /= 8;
        const double noisy = suv * (1 + 0.10 * gaussNoise(voxelKey(2, i, j, int(k))));
        vals[pet.index(i, j, int(k))] = float(std::max(0.0, noisy) * scale);
      }
  });
  io::DicomSeriesParams p = seriesParams("PT", 3, "080000", "CHEST", 5 * scale, 10 * scale);
  p.pet = io::DicomPetParams{};
  p.pet->injectedDoseBq = kDoseBq;
  p.pet->halfLifeS = kHalfLifeS;
  p.pet->injectionTime = "070000";
  writeDicomSeries(pet, out / "pet", p);
  std::printf("vobj-phantoms: PET %dx%dx%d (%.4g mm), %.1f Bq/ml per SUV: %.2f s\n", n, n, nz, pixel, scale,
              timer.seconds());
}

void writeCardiac(const fs::path& out) {
  Timer timer;
  const int n = 256, nz = 48, phases = 10;
  const double pixel = 0.7, thick = 2.0, rrMs = 1000;
  const LeftVentricle ed = LeftVentricle::atPhase(0);
  const dmat4 m = axialGrid(n, pixel, thick, 10, -30, ed.centre.z - thick * (nz - 1) / 2.0);
  std::vector<Volume> series;
  for (int t = 0; t < phases; ++t) {
    Volume v({n, n, nz}, VoxelType::Int16, m);
    v.metadata.modality = "CT";
    v.metadata.seriesDescription = "Phantom cardiac CT, ECG-gated, 10 phases";
    v.metadata.timeValueMs = rrMs * t / phases;
    series.push_back(std::move(v));
  }
  // Only the left ventricle moves: the rest is modelled once.
  std::vector<Tissue> still(std::size_t(n) * n * nz);
  parallelFor(0, nz, [&](std::int64_t k) {
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i)
        still[series[0].index(i, j, int(k))] =
            torso(series[0].worldPosition(dvec3(i, j, double(k))), nullptr);
  });
  parallelFor(0, std::int64_t(phases) * nz, [&](std::int64_t job) {
    const int t = int(job / nz), k = int(job % nz);
    const LeftVentricle lv = LeftVentricle::atPhase(double(t) / phases);
    Volume& v = series[std::size_t(t)];
    auto vals = v.voxels<std::int16_t>();
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i) {
        const dvec3 p = v.worldPosition(dvec3(i, j, k));
        const Tissue ti = withVentricle(still[v.index(i, j, k)], p, lv);
        const double noise = 15 * gaussNoise(voxelKey(3 + std::uint64_t(t), i, j, k));
        vals[v.index(i, j, k)] = std::int16_t(std::clamp(std::nearbyint(ti.hu + noise), -1024.0, 3071.0));
      }
  });
  io::DicomSeriesParams p = seriesParams("CT", 4, "075800", "HEART", 200, 700);
  p.cardiac = io::DicomCardiacParams{60000.0 / rrMs};
  writeDicomSeries(series, out / "cardiac", p);
  std::printf(
      "vobj-phantoms: cardiac CT %dx%dx%d x %d phases (%.4g x %.4g x %.4g mm), EDV %.1f ml, ESV %.1f ml: "
      "%.2f s\n",
      n, n, nz, phases, pixel, pixel, thick, LeftVentricle::edvMl, LeftVentricle::esvMl, timer.seconds());
}

int usage() {
  std::fprintf(stderr, "usage: vobj-phantoms -o DIR [--only ct|pet|cardiac|seg]\n");
  return 2;
}

}  // namespace

int main(int argc, char** argv) {
  fs::path out;
  std::string only;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if ((a == "-o" || a == "--output") && i + 1 < argc)
      out = argv[++i];
    else if (a == "--only" && i + 1 < argc)
      only = argv[++i];
    else if (a == "-h" || a == "--help")
      return usage(), 0;
    else
      return usage();
  }
  if (out.empty()) return usage();
  if (!only.empty() && only != "ct" && only != "pet" && only != "cardiac" && only != "seg") return usage();
  try {
    Timer timer;
    fs::create_directories(out);
    if (only.empty() || only == "ct") writeCt(out);
    if (only.empty() || only == "pet") writePet(out);
    if (only.empty() || only == "cardiac") writeCardiac(out);
    if (only == "seg") writeCtSegFromFiles(out);
    std::printf("vobj-phantoms: wrote %s in %.2f s\n", out.string().c_str(), timer.seconds());
  } catch (const vobj::Error& e) {
    std::fprintf(stderr, "vobj-phantoms: %s: %s\n", e.kind(), e.what());
    return 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "vobj-phantoms: error: %s\n", e.what());
    return 1;
  }
  return 0;
}
