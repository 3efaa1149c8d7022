// DICOM series writer on DCMTK. Every file is built from scratch (no template), so each tag written
// is one the modules below require or that readers (ours, dcm2niix, viewers) use.
#include "vobj/io/dicom_writer.h"

#include <dcmtk/config/osconfig.h>
#include <dcmtk/dcmdata/dcdeftag.h>
#include <dcmtk/dcmdata/dcfilefo.h>
#include <dcmtk/dcmdata/dcitem.h>
#include <dcmtk/dcmdata/dcsequen.h>
#include <dcmtk/dcmdata/dcuid.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

#include "vobj/core/atomic_file.h"
#include "vobj/core/error.h"
#include "vobj/core/parallel.h"

namespace vobj::io {
namespace fs = std::filesystem;

namespace {

std::uint64_t fnv1a(const std::string& s, std::uint64_t h) {
  for (unsigned char c : s) {
    h ^= c;
    h *= 0x100000001b3ull;
  }
  return h;
}
std::uint64_t mix(std::uint64_t z) {  // splitmix64 finaliser
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
  return z ^ (z >> 31);
}

// DS values are at most 16 characters. Shortest "%.*g" that fits, as written and as parsed back.
std::string formatDS(double v, double* parsed = nullptr) {
  if (!std::isfinite(v)) v = 0;
  char buf[64];
  for (int prec = 15; prec >= 1; --prec) {
    std::snprintf(buf, sizeof buf, "%.*g", prec, v);
    if (std::strlen(buf) <= 16) {
      // Shortest representation that still round-trips to the same printed value at this precision.
      if (parsed) *parsed = std::strtod(buf, nullptr);
      return buf;
    }
  }
  if (parsed) *parsed = 0;
  return "0";
}
std::string formatDSList(std::initializer_list<double> vs) {
  std::string s;
  for (double v : vs) {
    if (!s.empty()) s += '\\';
    // Tiny values from rounding (1e-17) become 0 to stay readable; positions are in mm.
    s += formatDS(std::abs(v) < 1e-12 ? 0.0 : v);
  }
  return s;
}
std::string formatIS(long long v) {
  return std::to_string(v);
}

struct SliceGeometry {
  dvec3 row, col, normal;
  double rowSpacing, colSpacing;  // PixelSpacing = [between rows (|c1|), between columns (|c0|)]
  double sliceSpacing;
};

SliceGeometry geometryOf(const dmat4& m) {
  SliceGeometry g{};
  const dvec3 c0(m[0]), c1(m[1]), c2(m[2]);
  g.colSpacing = glm::length(c0);
  g.rowSpacing = glm::length(c1);
  g.row = c0 / g.colSpacing;
  g.col = c1 / g.rowSpacing;
  g.normal = glm::normalize(glm::cross(g.row, g.col));
  g.sliceSpacing = std::abs(glm::dot(c2, g.normal));
  return g;
}

const char* sopClassFor(const std::string& modality) {
  if (modality == "CT") return UID_CTImageStorage;
  if (modality == "PT") return UID_PositronEmissionTomographyImageStorage;
  if (modality == "MR") return UID_MRImageStorage;
  return nullptr;
}

void put(DcmItem& item, const DcmTagKey& key, const std::string& value, const fs::path& path) {
  const OFCondition c = item.putAndInsertOFStringArray(key, value.c_str());
  if (c.bad())
    throw IoError(std::string("cannot set tag: ") + c.text(),
                  ErrorContext{path.string(), DcmTag(key).toString().c_str(), ""});
}
void putU16(DcmItem& item, const DcmTagKey& key, unsigned v) {
  item.putAndInsertUint16(key, Uint16(v));
}

struct Quantised {
  std::vector<std::uint16_t> words;  // raw 16-bit words (signed or unsigned per pixelRepresentation)
  double slope = 1, intercept = 0;
  int pixelRepresentation = 1;
  double minStored = 0, maxStored = 0;
};

Quantised quantiseSlice(const Volume& v, int k) {
  const glm::ivec3 d = v.dims();
  const std::size_t n = std::size_t(d.x) * std::size_t(d.y);
  const std::size_t base = v.index(0, 0, k);
  Quantised q;
  q.words.resize(n);
  switch (v.type()) {
    case VoxelType::Int16: {
      const auto src = v.voxels<std::int16_t>().subspan(base, n);
      std::memcpy(q.words.data(), src.data(), n * 2);
      q.pixelRepresentation = 1;
      q.slope = v.rescaleSlope;
      q.intercept = v.rescaleIntercept;
      break;
    }
    case VoxelType::UInt16:
    case VoxelType::UInt8: {
      for (std::size_t i = 0; i < n; ++i) q.words[i] = std::uint16_t(v.storedValue(base + i));
      q.pixelRepresentation = 0;
      q.slope = v.rescaleSlope;
      q.intercept = v.rescaleIntercept;
      break;
    }
    case VoxelType::Float32: {
      const auto src = v.voxels<float>().subspan(base, n);
      double lo = 0, hi = 0;
      bool integral = true;
      for (float x : src) {
        const double p = std::isfinite(x) ? double(x) * v.rescaleSlope + v.rescaleIntercept : 0.0;
        lo = std::min(lo, p);
        hi = std::max(hi, p);
        integral = integral && p == std::nearbyint(p);
      }
      const double big = std::max(std::abs(lo), std::abs(hi));
      double slope = 1.0;
      if (!(integral && big <= 32767)) {
        formatDS(big > 0 ? big / 32767.0 * (1 + 1e-9) : 1.0, &slope);
        if (slope <= 0) slope = 1.0;
        while (big / slope > 32767.0) slope *= 1.0 + 1e-6;  // the written slope rounded down
      }
      q.slope = slope;
      q.intercept = 0;
      q.pixelRepresentation = 1;
      for (std::size_t i = 0; i < n; ++i) {
        const double p = std::isfinite(src[i]) ? double(src[i]) * v.rescaleSlope + v.rescaleIntercept : 0.0;
        const auto s = std::int16_t(std::clamp(std::nearbyint(p / slope), -32768.0, 32767.0));
        std::memcpy(&q.words[i], &s, 2);
      }
      break;
    }
  }
  q.minStored = std::numeric_limits<double>::max();
  q.maxStored = std::numeric_limits<double>::lowest();
  for (std::uint16_t w : q.words) {
    const double s = q.pixelRepresentation ? double(std::int16_t(w)) : double(w);
    q.minStored = std::min(q.minStored, s);
    q.maxStored = std::max(q.maxStored, s);
  }
  return q;
}

}  // namespace

std::string deterministicUid(const std::string& key) {
  const std::uint64_t hi = mix(fnv1a(key, 0xcbf29ce484222325ull)) & 0x7fffffffffffffffull;
  const std::uint64_t lo = mix(fnv1a(key, 0x84222325cbf29ce4ull) ^ 0x9e3779b97f4a7c15ull);
  // 127-bit value as four 32-bit limbs, most significant first; long division by 10 for digits.
  std::uint32_t limb[4] = {std::uint32_t(hi >> 32), std::uint32_t(hi), std::uint32_t(lo >> 32),
                           std::uint32_t(lo)};
  if ((limb[0] | limb[1] | limb[2] | limb[3]) == 0) limb[3] = 1;
  std::string digits;
  while (limb[0] | limb[1] | limb[2] | limb[3]) {
    std::uint64_t rem = 0;
    for (std::uint32_t& l : limb) {
      const std::uint64_t cur = (rem << 32) | l;
      l = std::uint32_t(cur / 10);
      rem = cur % 10;
    }
    digits.push_back(char('0' + int(rem)));
  }
  std::reverse(digits.begin(), digits.end());
  return "2.25." + digits;
}

std::vector<fs::path> writeDicomSeries(const Volume& volume, const fs::path& folder,
                                       const DicomSeriesParams& params) {
  return writeDicomSeries(std::span<const Volume>(&volume, 1), folder, params);
}

namespace {

// What every file of a series shares.
struct SeriesWriter {
  explicit SeriesWriter(const DicomSeriesParams& params) : p(params) {}
  const DicomSeriesParams& p;
  const char* sopClass = nullptr;
  std::string studyUid, forUid, seriesUid, description, seriesDate, seriesTime, acqTime;
  SliceGeometry g{};
  glm::ivec3 d{0};
  int nt = 0, nz = 0;
  DicomPetParams pet{};
  bool isPet = false;
  double rrMs = 0.0;
};

// SOP Common, Patient, General Study, General Series, Frame of Reference, General Equipment.
void putStudyAndSeries(DcmDataset& ds, const SeriesWriter& w, const std::string& sopUid, const fs::path& path) {
  auto S = [&](const DcmTagKey& key, const std::string& value) { put(ds, key, value, path); };
  // SOP Common
  S(DCM_SpecificCharacterSet, "ISO_IR 100");
  S(DCM_SOPClassUID, w.sopClass);
  S(DCM_SOPInstanceUID, sopUid);
  S(DCM_InstanceCreationDate, w.p.studyDate);
  S(DCM_InstanceCreationTime, w.p.studyTime);
  // Patient
  S(DCM_PatientName, w.p.patientName);
  S(DCM_PatientID, w.p.patientId);
  S(DCM_PatientBirthDate, w.p.patientBirthDate);
  S(DCM_PatientSex, w.p.patientSex);
  if (w.p.patientWeightKg) S(DCM_PatientWeight, formatDS(*w.p.patientWeightKg));
  if (w.p.patientSizeM) S(DCM_PatientSize, formatDS(*w.p.patientSizeM));
  // General Study
  S(DCM_StudyInstanceUID, w.studyUid);
  S(DCM_StudyDate, w.p.studyDate);
  S(DCM_StudyTime, w.p.studyTime);
  S(DCM_ReferringPhysicianName, "");
  S(DCM_StudyID, w.p.studyId);
  S(DCM_AccessionNumber, w.p.accessionNumber);
  S(DCM_StudyDescription, w.p.studyDescription);
  // General Series
  S(DCM_Modality, w.p.modality);
  S(DCM_SeriesInstanceUID, w.seriesUid);
  S(DCM_SeriesNumber, formatIS(w.p.seriesNumber));
  S(DCM_SeriesDescription, w.description);
  S(DCM_SeriesDate, w.seriesDate);
  S(DCM_SeriesTime, w.seriesTime);
  S(DCM_PatientPosition, "HFS");
  S(DCM_BodyPartExamined, w.p.bodyPartExamined);
  // Frame of Reference
  S(DCM_FrameOfReferenceUID, w.forUid);
  S(DCM_PositionReferenceIndicator, "");
  // General Equipment
  S(DCM_Manufacturer, "VObjects");
  S(DCM_ManufacturerModelName, "vobj-phantoms");
  S(DCM_SoftwareVersions, "vobj 0.1");
}

// General Image, Image Plane and Image Pixel (all but the pixel data) of slice k of v.
void putImage(DcmDataset& ds, const SeriesWriter& w, const Volume& v, int k, int instance, const Quantised& q,
              const fs::path& path) {
  auto S = [&](const DcmTagKey& key, const std::string& value) { put(ds, key, value, path); };
  // General Image
  S(DCM_InstanceNumber, formatIS(instance));
  S(DCM_ImageType, w.isPet ? "ORIGINAL\\PRIMARY" : "ORIGINAL\\PRIMARY\\AXIAL");
  S(DCM_AcquisitionNumber, "1");
  S(DCM_AcquisitionDate, w.seriesDate);
  S(DCM_AcquisitionTime, w.acqTime);
  S(DCM_ContentDate, w.seriesDate);
  S(DCM_ContentTime, w.acqTime);
  // Image Plane
  const dvec3 ipp = v.worldPosition(dvec3(0, 0, k));
  S(DCM_ImagePositionPatient, formatDSList({ipp.x, ipp.y, ipp.z}));
  S(DCM_ImageOrientationPatient, formatDSList({w.g.row.x, w.g.row.y, w.g.row.z, w.g.col.x, w.g.col.y, w.g.col.z}));
  S(DCM_PixelSpacing, formatDSList({w.g.rowSpacing, w.g.colSpacing}));
  S(DCM_SliceThickness, formatDS(w.g.sliceSpacing));
  S(DCM_SpacingBetweenSlices, formatDS(w.g.sliceSpacing));
  S(DCM_SliceLocation, formatDS(glm::dot(ipp, w.g.normal)));
  // Image Pixel
  putU16(ds, DCM_SamplesPerPixel, 1);
  S(DCM_PhotometricInterpretation, "MONOCHROME2");
  putU16(ds, DCM_Rows, unsigned(w.d.y));
  putU16(ds, DCM_Columns, unsigned(w.d.x));
  putU16(ds, DCM_BitsAllocated, 16);
  putU16(ds, DCM_BitsStored, 16);
  putU16(ds, DCM_HighBit, 15);
  putU16(ds, DCM_PixelRepresentation, unsigned(q.pixelRepresentation));
  if (q.pixelRepresentation) {
    ds.putAndInsertSint16(DCM_SmallestImagePixelValue, Sint16(q.minStored));
    ds.putAndInsertSint16(DCM_LargestImagePixelValue, Sint16(q.maxStored));
  } else {
    ds.putAndInsertUint16(DCM_SmallestImagePixelValue, Uint16(q.minStored));
    ds.putAndInsertUint16(DCM_LargestImagePixelValue, Uint16(q.maxStored));
  }
  S(DCM_RescaleIntercept, formatDS(q.intercept));
  S(DCM_RescaleSlope, formatDS(q.slope));
  if (w.p.modality == "CT") S(DCM_RescaleType, "HU");
  if (w.p.windowCenter && w.p.windowWidth) {
    S(DCM_WindowCenter, formatDS(*w.p.windowCenter));
    S(DCM_WindowWidth, formatDS(*w.p.windowWidth));
  }
}

// CT, MR or PET image module; for PET the radiopharmaceutical.
void putModality(DcmDataset& ds, const SeriesWriter& w, int k, const fs::path& path) {
  auto S = [&](const DcmTagKey& key, const std::string& value) { put(ds, key, value, path); };
  // Modality modules
  if (w.p.modality == "CT") {
    S(DCM_KVP, "120");
    S(DCM_ConvolutionKernel, "STANDARD");
    S(DCM_DataCollectionDiameter, "500");
    S(DCM_ReconstructionDiameter, formatDS(w.g.colSpacing * w.d.x));
    S(DCM_GantryDetectorTilt, "0");
    S(DCM_ScanOptions, w.p.cardiac ? "CARDIAC GATING" : "HELICAL MODE");
  } else if (w.p.modality == "MR") {
    S(DCM_ScanningSequence, "GR");
    S(DCM_SequenceVariant, "NONE");
    S(DCM_ScanOptions, "");
    S(DCM_MRAcquisitionType, "3D");
    S(DCM_RepetitionTime, "5");
    S(DCM_EchoTime, "2");
    S(DCM_EchoTrainLength, "1");
    S(DCM_MagneticFieldStrength, "1.5");
  } else if (w.isPet) {
    S(DCM_Units, w.pet.units);
    S(DCM_CountsSource, "EMISSION");
    S(DCM_SeriesType, "STATIC\\IMAGE");
    S(DCM_CorrectedImage, w.pet.correctedImage);
    S(DCM_DecayCorrection, w.pet.decayCorrection);
    S(DCM_RandomsCorrectionMethod, "DLYD");
    S(DCM_AttenuationCorrectionMethod, "CT");
    S(DCM_ReconstructionMethod, "OSEM");
    putU16(ds, DCM_NumberOfSlices, unsigned(w.nz));
    putU16(ds, DCM_ImageIndex, unsigned(k + 1));
    S(DCM_FrameReferenceTime, "0");
    S(DCM_ActualFrameDuration, formatIS(std::lround(w.pet.frameDurationMs)));
    S(DCM_DecayFactor, "1");
    DcmItem* radio = nullptr;
    if (ds.findOrCreateSequenceItem(DCM_RadiopharmaceuticalInformationSequence, radio, 0).bad() || !radio)
      throw IoError("cannot create RadiopharmaceuticalInformationSequence",
                    ErrorContext{path.string(), "(0054,0016)", ""});
    put(*radio, DCM_Radiopharmaceutical, w.pet.radiopharmaceutical, path);
    put(*radio, DCM_RadiopharmaceuticalStartTime, w.pet.injectionTime, path);
    put(*radio, DCM_RadiopharmaceuticalStartDateTime, w.seriesDate + w.pet.injectionTime, path);
    put(*radio, DCM_RadionuclideTotalDose, formatDS(w.pet.injectedDoseBq), path);
    put(*radio, DCM_RadionuclideHalfLife, formatDS(w.pet.halfLifeS), path);
    put(*radio, DCM_RadionuclidePositronFraction, formatDS(w.pet.positronFraction), path);
    DcmItem* code = nullptr;
    if (radio->findOrCreateSequenceItem(DCM_RadionuclideCodeSequence, code, 0).good() && code) {
      put(*code, DCM_CodeValue, "C-111A1", path);
      put(*code, DCM_CodingSchemeDesignator, "SRT", path);
      put(*code, DCM_CodeMeaning, "^18^Fluorine", path);
    }
  }
}

// Time point t of a time series; trigger times of a cardiac one.
void putTemporal(DcmDataset& ds, const SeriesWriter& w, const Volume& v, int t, const fs::path& path) {
  auto S = [&](const DcmTagKey& key, const std::string& value) { put(ds, key, value, path); };
  if (w.nt > 1 || w.p.cardiac) {
    S(DCM_TemporalPositionIdentifier, formatIS(t + 1));
    S(DCM_NumberOfTemporalPositions, formatIS(w.nt));
  }
  if (w.p.cardiac) {
    const double trigger = v.metadata.timeValueMs.value_or(w.rrMs * t / w.nt);
    S(DCM_TriggerTime, formatDS(trigger));
    ds.putAndInsertFloat32(DCM_NominalPercentageOfCardiacPhase, Float32(100.0 * t / w.nt));  // VR FL
    S(DCM_CardiacNumberOfImages, formatIS(w.nt));
    S(DCM_HeartRate, formatIS(std::lround(w.p.cardiac->heartRateBpm)));
    S(DCM_NominalInterval, formatIS(std::lround(w.rrMs)));
    S(DCM_BeatRejectionFlag, "N");
  }
}

// Slice k of time point t as one Part 10 file.
void writeSlice(const SeriesWriter& w, const Volume& v, int t, int k, int instance, const fs::path& path) {
  const std::string sopUid = deterministicUid(w.seriesUid + "/instance/" + std::to_string(instance));
  DcmFileFormat file;
  DcmDataset& ds = *file.getDataset();
  putStudyAndSeries(ds, w, sopUid, path);
  const Quantised q = quantiseSlice(v, k);
  putImage(ds, w, v, k, instance, q, path);
  putModality(ds, w, k, path);
  putTemporal(ds, w, v, t, path);
  const OFCondition pc =
      ds.putAndInsertUint16Array(DCM_PixelData, q.words.data(), static_cast<unsigned long>(q.words.size()));
  if (pc.bad())
    throw IoError(std::string("cannot store pixel data: ") + pc.text(),
                  ErrorContext{path.string(), "(7FE0,0010) PixelData", ""});
  writeFileAtomically(path, [&](const fs::path& tmp) {
    const OFCondition sc =
        file.saveFile(tmp.c_str(), EXS_LittleEndianExplicit, EET_ExplicitLength, EGL_recalcGL, EPD_noChange);
    if (sc.bad())
      throw IoError(std::string("cannot write DICOM file: ") + sc.text(), ErrorContext{path.string(), "", ""});
  });
}

}  // namespace

std::vector<fs::path> writeDicomSeries(std::span<const Volume> vols, const fs::path& folder,
                                       const DicomSeriesParams& p) {
  const ErrorContext ctx{folder.string(), "", ""};
  if (vols.empty()) throw ArgumentError("writeDicomSeries: no volume", ctx);
  SeriesWriter w(p);
  w.sopClass = sopClassFor(p.modality);
  if (!w.sopClass)
    throw ArgumentError("writeDicomSeries: modality must be CT, PT or MR, got '" + p.modality + "'", ctx);
  const Volume& v0 = vols.front();
  w.d = v0.dims();
  if (w.d.x > 65535 || w.d.y > 65535) throw ArgumentError("writeDicomSeries: more than 65535 rows or columns", ctx);
  for (const Volume& v : vols)
    if (v.dims() != w.d || v.worldFromVoxel() != v0.worldFromVoxel())
      throw ArgumentError("writeDicomSeries: time points differ in dims or geometry", ctx);
  std::error_code ec;
  fs::create_directories(folder, ec);
  if (ec) throw IoError("cannot create folder: " + ec.message(), ctx);

  w.studyUid = !p.studyInstanceUid.empty() ? p.studyInstanceUid : deterministicUid(p.uidSeed + "/study");
  w.forUid = !p.frameOfReferenceUid.empty() ? p.frameOfReferenceUid
                                            : deterministicUid(p.uidSeed + "/frame-of-reference");
  w.seriesUid = !p.seriesInstanceUid.empty()
                    ? p.seriesInstanceUid
                    : deterministicUid(p.uidSeed + "/series/" + std::to_string(p.seriesNumber));
  w.description = !p.seriesDescription.empty() ? p.seriesDescription : v0.metadata.seriesDescription;
  w.seriesDate = !p.seriesDate.empty() ? p.seriesDate : p.studyDate;
  w.seriesTime = !p.seriesTime.empty() ? p.seriesTime : p.studyTime;
  w.acqTime = !p.acquisitionTime.empty() ? p.acquisitionTime : w.seriesTime;
  w.g = geometryOf(v0.worldFromVoxel());
  w.nt = int(vols.size());
  w.nz = w.d.z;
  w.pet = p.pet.value_or(DicomPetParams{});
  w.isPet = p.modality == "PT";
  w.rrMs = p.cardiac ? 60000.0 / p.cardiac->heartRateBpm : 0.0;

  std::vector<fs::path> files(std::size_t(w.nt) * std::size_t(w.nz));
  for (std::size_t i = 0; i < files.size(); ++i) {
    char name[32];
    std::snprintf(name, sizeof name, "%06zu.dcm", i + 1);
    files[i] = folder / (p.filePrefix + name);
  }
  parallelFor(0, std::int64_t(files.size()), [&](std::int64_t fileIndex) {
    const int t = int(fileIndex / w.nz), k = int(fileIndex % w.nz);
    writeSlice(w, vols[std::size_t(t)], t, k, int(fileIndex) + 1, files[std::size_t(fileIndex)]);
  });
  return files;
}

}  // namespace vobj::io
