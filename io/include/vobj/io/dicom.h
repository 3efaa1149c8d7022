#pragma once
// DICOM reading in three steps, so that looking at a folder never costs a pixel decode:
//   scanDicom()     headers only (parsing stops before Pixel Data), files and folders, DICOMDIR;
//   groupDicom()    studies -> series -> volume plans (sorted slices, geometry, warnings, SUV, time);
//   loadPlan()      decodes the frames of one plan into a Volume.
// No DCMTK or ITK type appears here.
#include <array>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "vobj/core/volume.h"

namespace vobj::io {

// One frame (a single-frame file has one) as its header describes it.
struct DicomFrame {
  int index = 0;                             // frame number inside its file, from 0
  std::optional<dvec3> position;             // ImagePositionPatient (mm, LPS)
  std::optional<std::array<double, 6>> orientation;  // ImageOrientationPatient: row dir, column dir
  std::optional<std::array<double, 2>> pixelSpacing; // PixelSpacing: between rows, between columns
  std::optional<double> sliceThickness;
  double rescaleSlope = 1.0;
  double rescaleIntercept = 0.0;
  std::optional<double> triggerTimeMs;       // TriggerTime / NominalCardiacTriggerDelayTime
  std::optional<int> temporalPosition;       // TemporalPositionIdentifier / TemporalPositionIndex
  std::optional<double> cardiacPhasePercent; // NominalPercentageOfCardiacPhase
  std::optional<double> acquisitionTimeS;    // AcquisitionTime (or FrameAcquisitionDateTime), s of day
  std::optional<int> instanceNumber;         // reported only; never used to sort
};

// Radiopharmaceutical and timing fields a PET SUV needs (raw strings where the format matters).
struct DicomPetInfo {
  std::string units;            // (0054,1001) Units
  std::string decayCorrection;  // (0054,1102) DecayCorrection
  std::string correctedImage;   // (0028,0051) CorrectedImage, values joined by '\'
  std::string seriesDate, seriesTime, acquisitionDate, acquisitionTime;
  std::string injectionTime, injectionDateTime;  // RadiopharmaceuticalStartTime / StartDateTime
  std::optional<double> totalDoseBq, halfLifeS, patientWeightKg;
};

// Everything scanDicom() learns from one file's header.
struct DicomFile {
  std::filesystem::path path;
  std::uintmax_t fileSize = 0;
  std::string transferSyntaxUid, sopClassUid, sopInstanceUid;
  std::string studyUid, seriesUid, frameOfReferenceUid;
  std::string modality, seriesDescription, studyDescription, patientName, photometric, rescaleType;
  std::string imageType;
  int seriesNumber = 0;
  int rows = 0, columns = 0, numberOfFrames = 1, samplesPerPixel = 1;
  int bitsAllocated = 0, bitsStored = 0, highBit = 0, pixelRepresentation = 0;
  bool enhanced = false;         // per-frame functional groups were read
  std::optional<int> cardiacNumberOfImages;
  std::optional<double> pixelPaddingValue;  // (0028,0120), stored units, signed per PixelRepresentation
  std::optional<double> echoTime;
  DicomPetInfo pet;
  std::vector<DicomFrame> frames;
  std::vector<std::string> warnings;  // header caveats carried into the volume's warnings
  // Later files (in path order) with this SOPInstanceUID whose headers describe the same image:
  // same series, grid, frames, pixel format, rescale and time keys (sameImageDifference()). loadPlan() decodes the first
  // of them that works when this file's pixel data cannot be decoded, and says so in a warning.
  // Duplicates that disagree are problems of the scan, never alternates.
  std::vector<DicomFile> alternates;
};

// A file that could not be used, and why.
struct DicomProblem {
  std::string path;
  std::string tag;      // "(gggg,eeee) Keyword" when one element is to blame
  std::string message;
};

struct DicomScan {
  std::vector<DicomFile> files;        // image files, in path order
  std::vector<DicomProblem> problems;  // unreadable or unusable files, in path order
};

// Where one slice of a plan comes from.
struct DicomSliceRef {
  int file = 0;   // index into DicomScan::files
  int frame = 0;  // index into DicomFile::frames
  double slope = 1.0, intercept = 0.0;
  double normalPosition = 0.0;  // ImagePositionPatient projected on the slice normal (mm)
};

// One volume to be decoded: geometry and metadata are final; only the voxels are missing.
struct DicomVolumePlan {
  glm::ivec3 dims{0};
  dmat4 worldFromVoxel{1.0};
  std::vector<DicomSliceRef> slices;  // sorted along the normal, one per source slice
  // When the source spacing is not uniform: output slice k lies at this fractional source index.
  std::vector<double> resampleAt;
  VolumeMetadata metadata;
};

struct DicomSeries {
  std::string studyUid, seriesUid, frameOfReferenceUid, modality, description;
  std::vector<std::string> memberSeriesUids;  // several for a dynamic series (one series per time)
  int seriesNumber = 0;
  std::vector<DicomVolumePlan> volumes;       // one per time point, in time order
};

// Headers of every file under `paths` (files, folders searched recursively, DICOMDIR files whose
// records are followed). Non-DICOM files and files without usable image headers become problems.
// threads <= 0: defaultThreadCount().
DicomScan scanDicom(const std::vector<std::filesystem::path>& paths, int threads = 0);

// Empty when two headers of one SOPInstanceUID describe the same image (see DicomFile::alternates),
// else the first element that differs ("(0020,0032) ImagePositionPatient").
std::string sameImageDifference(const DicomFile& a, const DicomFile& b);

// Header of one file; throws DicomError naming the file and tag when it is not a usable image.
DicomFile readDicomHeader(const std::filesystem::path& path);

// Studies and series of a scan, each split into volumes by orientation, size and time. Files that
// cannot join a volume (missing orientation, NaN spacing, ...) are added to scan.problems.
std::vector<DicomSeries> groupDicom(DicomScan& scan);

// Decodes the voxels of one plan, in parallel over slices. Throws DicomError for undecodable pixel
// data (the message names the file, the tag and the transfer syntax).
Volume loadPlan(const DicomScan& scan, const DicomVolumePlan& plan, int threads = 0);

// Stored values of every frame of a file, frame after frame (rows x columns each, row-major),
// masked to BitsStored and sign-extended per PixelRepresentation. Throws DicomError. Caveats of
// the pixel data (trailing bytes the header does not account for) go to `warnings` when given.
std::vector<double> decodeFrames(const DicomFile& file, std::vector<std::string>* warnings = nullptr);

// Human-readable name of a transfer syntax UID ("JPEG-LS lossless"), or the UID itself.
std::string transferSyntaxName(const std::string& uid);

}  // namespace vobj::io
