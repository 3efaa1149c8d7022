#pragma once
// Writes a Volume (or a time series of them) as a real single-frame DICOM series: one Part 10 file
// per slice, CT Image Storage, PET Image Storage or MR Image Storage, explicit VR little endian.
// Geometry comes from worldFromVoxel (patient LPS mm): ImageOrientationPatient from the first two
// columns, PixelSpacing from their lengths, ImagePositionPatient = worldFromVoxel * (0, 0, k), and
// SliceThickness / SpacingBetweenSlices from the third column projected on the slice normal.
// Pixels are 16-bit. int16 / uint16 volumes keep their stored values and rescale; uint8 becomes
// uint16; float32 is quantised per slice to int16 with its own RescaleSlope (as PET scanners do),
// the slope written with at most 16 characters and used exactly as written.
// UIDs are derived from a seed ("2.25." + 128-bit hash), so output is byte-for-byte deterministic;
// two series written with the same seed share Study and Frame of Reference UIDs.
// No DCMTK type appears here.
#include <filesystem>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "vobj/core/volume.h"

namespace vobj::io {

struct DicomPetParams {
  std::string units = "BQML";                                        // (0054,1001)
  std::string decayCorrection = "START";                             // (0054,1102)
  std::string correctedImage = "DECY\\ATTN\\SCAT\\DTIM\\RAN\\NORM";  // (0028,0051)
  std::string radiopharmaceutical = "Fludeoxyglucose";
  std::string injectionTime = "070000";  // RadiopharmaceuticalStartTime, HHMMSS
  double injectedDoseBq = 370e6;         // RadionuclideTotalDose
  double halfLifeS = 6586.2;             // RadionuclideHalfLife (F-18)
  double positronFraction = 0.9673;
  double frameDurationMs = 180000;  // ActualFrameDuration
};

// Per time point of an ECG-gated series (one entry per Volume passed).
struct DicomCardiacParams {
  double heartRateBpm = 60;  // HeartRate; R-R interval = 60000 / rate ms
};

struct DicomSeriesParams {
  std::string modality = "CT";   // CT, PT or MR: picks the SOP class and modality modules
  std::string uidSeed = "vobj";  // UIDs derive from it; empty UID fields below are derived
  std::string studyInstanceUid, seriesInstanceUid, frameOfReferenceUid;
  std::string patientName = "VObjects^Phantom", patientId = "VOBJ0001", patientBirthDate = "19600101",
              patientSex = "O";
  std::optional<double> patientWeightKg, patientSizeM;
  std::string studyDate = "20240101", studyTime = "080000", studyId = "1", accessionNumber = "";
  std::string studyDescription = "VObjects phantom study";
  std::string seriesDescription;                        // defaults to volume.metadata.seriesDescription
  std::string seriesDate, seriesTime, acquisitionTime;  // default to studyDate / studyTime
  int seriesNumber = 1;
  std::string bodyPartExamined = "CHEST";
  std::optional<double> windowCenter, windowWidth;
  std::optional<DicomPetParams> pet;          // required content for modality PT (defaults used)
  std::optional<DicomCardiacParams> cardiac;  // time series written as ECG-gated phases
  std::string filePrefix = "IM";              // files are <prefix><6-digit instance>.dcm
};

// Writes `volume` into `folder` (created if needed); returns the files in instance order.
// Throws ArgumentError for an unknown modality or a volume that cannot be written (more than
// 65535 rows/columns), IoError naming the file when writing fails.
std::vector<std::filesystem::path> writeDicomSeries(const Volume& volume, const std::filesystem::path& folder,
                                                    const DicomSeriesParams& params = {});

// A time series as one series: every Volume is a phase/time point with the same geometry.
// With params.cardiac: TriggerTime = timeValueMs (or t * RR / n), NominalPercentageOfCardiacPhase,
// CardiacNumberOfImages = phases, TemporalPositionIdentifier = t + 1, NumberOfTemporalPositions.
// Instance numbers run phase-major (phase 0 slices first).
std::vector<std::filesystem::path> writeDicomSeries(std::span<const Volume> timePoints,
                                                    const std::filesystem::path& folder,
                                                    const DicomSeriesParams& params = {});

// Deterministic DICOM UID "2.25.<decimal of a 127-bit hash of key>" (at most 44 characters).
std::string deterministicUid(const std::string& key);

}  // namespace vobj::io
