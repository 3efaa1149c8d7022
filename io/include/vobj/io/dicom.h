#pragma once
// DICOM reading in three steps, so that looking at a folder never costs a pixel decode:
//   scanDicom()     headers only (parsing stops before Pixel Data), files and folders, DICOMDIR;
//   groupDicom()    studies -> series -> volume plans (sorted slices, geometry, warnings, SUV, time);
//   loadPlan()      decodes the frames of one plan into a Volume.
// No DCMTK or ITK type appears here.
#include <array>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "vobj/core/error.h"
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
  std::optional<double> contentTimeS;        // ContentTime, s of day
  std::optional<int> instanceNumber;         // sorts volumes only with NumberOfTemporalPositions
  std::optional<int> echoNumber;             // EchoNumbers (0018,0086)
  std::optional<double> echoTimeMs;          // EchoTime, or EffectiveEchoTime of an enhanced frame
  std::optional<double> bValue;              // (0018,9087) DiffusionBValue or the vendor's private one
  std::optional<dvec3> gradient;             // (0018,9089) DiffusionGradientOrientation or private
  std::string frameType;                     // FrameType (enhanced) or ImageType, values joined by '\\'
  std::vector<int> dimensionIndex;           // DimensionIndexValues without the spatial indices
};

// A Siemens mosaic: one stored image holding a whole volume as tiles (ImageType MOSAIC). The file's
// rows/columns are one tile's and its frames are the tiles; decodeFrames() cuts them.
struct DicomMosaic {
  int tiles = 0;         // NumberOfImagesInMosaic
  int perRow = 0;        // tiles across (and down) the stored image: ceil(sqrt(tiles))
  int storedRows = 0, storedColumns = 0;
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
  std::optional<double> repetitionTimeMs;         // (0018,0080) RepetitionTime
  std::optional<double> spacingBetweenSlices;     // (0018,0088)
  std::optional<int> numberOfTemporalPositions;   // (0020,0105)
  std::string manufacturer;
  std::string dimensionMeaning;  // what the non-spatial DimensionIndexValues index ("time", "echo", ...)
  std::optional<DicomMosaic> mosaic;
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
  // Series (by SeriesInstanceUID) left out by groupDicom() for repeated slice positions that no key
  // tells apart; each problem (also in `problems`) names two files. load() turns it into a DicomError.
  std::map<std::string, DicomProblem> ambiguous;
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
  int stack = 0, stackCount = 1;  // several stacks of one SeriesInstanceUID (other orientation or size)
  // What tells the volumes apart (a DICOM keyword such as "InstanceNumber", "" for one volume) and
  // what the fourth dimension means: "time", "phase", "echo", "b-value", "frame type" or "index".
  std::string volumeKey, volumeMeaning;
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

struct DicomGroupOptions {
  // Repeated slice positions that no key tells apart: false makes the series a problem naming two
  // of its files (DicomScan::ambiguous); true keeps, at each position, the frame with the lowest
  // InstanceNumber (then SOPInstanceUID) and says so in a warning.
  bool allowAmbiguous = false;
};

// Studies and series of a scan, each split into stacks (orientation, size) and volumes. Volumes at
// repeated slice positions are told apart by the first of these keys that gives every frame at a
// position a distinct value (docs/dicom.md): DimensionIndexValues (enhanced, without the spatial
// indices), TemporalPositionIdentifier / TemporalPositionIndex, TriggerTime,
// NominalPercentageOfCardiacPhase, AcquisitionTime, ContentTime, InstanceNumber (only with
// NumberOfTemporalPositions > 1), EchoNumbers, diffusion b-value and gradient, FrameType/ImageType.
// The result never depends on file names or directory order. Files that cannot join a volume
// (missing orientation, NaN spacing, ambiguous positions) are added to scan.problems.
std::vector<DicomSeries> groupDicom(DicomScan& scan, const DicomGroupOptions& options = {});

// Told after each file of a plan is decoded: the files decoded so far and the plan's file count.
// Returning false stops the decode. Called from the decoding threads, one call at a time.
using DecodeProgress = std::function<bool(int done, int total)>;

// Thrown by loadPlan when its progress returned false: no volume is made.
class LoadCancelled : public Error {
 public:
  using Error::Error;
  const char* kind() const override { return "cancelled"; }
};

// Decodes the voxels of one plan, in parallel over slices. Throws DicomError for undecodable pixel
// data (the message names the file, the tag and the transfer syntax), LoadCancelled when
// `progress` stops it (the files not yet started are not read).
Volume loadPlan(const DicomScan& scan, const DicomVolumePlan& plan, int threads = 0,
                const DecodeProgress& progress = {});

// Stored values of every frame of a file, frame after frame (rows x columns each, row-major),
// masked to BitsStored and sign-extended per PixelRepresentation. Throws DicomError. Caveats of
// the pixel data (trailing bytes the header does not account for) go to `warnings` when given.
std::vector<double> decodeFrames(const DicomFile& file, std::vector<std::string>* warnings = nullptr);

// Human-readable name of a transfer syntax UID ("JPEG-LS lossless"), or the UID itself.
std::string transferSyntaxName(const std::string& uid);

}  // namespace vobj::io
