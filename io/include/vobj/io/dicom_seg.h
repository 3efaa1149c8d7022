#pragma once
// DICOM Segmentation objects (SEG, SOP Class 1.2.840.10008.5.1.4.1.1.66.4) as label volumes, read
// and written with DCMTK's dcmseg. A SEG stores, per segment, frames of 1-bit (BINARY) or 8-bit
// (FRACTIONAL) pixels, each frame placed by its own Plane Position (Patient) and the Plane
// Orientation (Patient) / Pixel Measures of its functional groups. Reading maps every frame onto
// the voxels of the image it segments (a reference grid): a frame's pixels must land on voxel
// centres (same orientation up to axis order and sign, same pixel spacing, positions on the grid
// within a tolerance), never resampled, since a label moved by half a voxel is a wrong label.
// No DCMTK type appears here.
#include <array>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "vobj/core/volume.h"

namespace vobj::io {

inline constexpr const char* kSegmentationStorageUid = "1.2.840.10008.5.1.4.1.1.66.4";

// One item of the Segment Sequence (0062,0002).
struct DicomSegment {
  int number = 0;             // Segment Number (0062,0004): the value of its voxels in the label volume
  std::string label;          // Segment Label (0062,0005)
  std::string description;    // Segment Description (0062,0006), "" when absent
  std::string algorithmType;  // Segment Algorithm Type (0062,0008): AUTOMATIC, SEMIAUTOMATIC, MANUAL
  std::string category;       // code meaning of the Segmented Property Category Code Sequence
  std::string categoryCode;   // its "SCHEME:VALUE" ("SCT:123037004"); written as 99VOBJ:0 when empty
  std::string type;           // code meaning of the Segmented Property Type Code Sequence
  std::string typeCode;       // its "SCHEME:VALUE" ("SCT:10200004")
  std::int64_t voxels = 0;    // read: voxels of the label volume holding this number
};

// What to do where two segments claim one voxel (a tumour drawn inside its organ): the label
// volume holds one number per voxel.
enum class SegmentOverlap {
  Error,             // a DicomError naming the two segments and the voxel
  HigherNumberWins,  // the voxel takes the higher Segment Number
};

struct DicomSegReadOptions {
  // A frame's corner pixels must lie within this distance (in reference voxels, along each axis)
  // of reference voxel centres.
  double toleranceVoxels = 0.01;
  SegmentOverlap overlap = SegmentOverlap::Error;
  // FRACTIONAL segmentations: a voxel belongs to a segment from this fraction of
  // MaximumFractionalValue on (probability or occupancy alike).
  double fractionalThreshold = 0.5;
};

struct DicomSegLabels {
  // On the reference grid (its dims and worldFromVoxel): the Segment Number per voxel, 0 outside
  // every segment; uint8 for up to 255 segments, uint16 beyond. metadata.labelNames lists the
  // segments; metadata.modality is "SEG", its UIDs and sourcePath are the SEG's.
  Volume labels;
  std::vector<DicomSegment> segments;             // in Segment Number order
  std::string segmentationType;                   // "BINARY" or "FRACTIONAL"
  std::string fractionalType;                     // "PROBABILITY" or "OCCUPANCY" for FRACTIONAL, else ""
  std::vector<std::string> referencedSeriesUids;  // (0008,1115) ReferencedSeriesSequence
  int frames = 0;
};

// True when `path` is a DICOM file whose SOP Class is Segmentation Storage (meta header or
// dataset; reads no pixel data). False for anything else, including unreadable files.
bool isDicomSegFile(const std::filesystem::path& path);

// The segments of `file` mapped onto `reference`'s grid. Throws DicomError naming the file and the
// tag for: not a SEG, no frames, a missing or inconsistent Segment Sequence, unsupported
// Segmentation Type / Fractional Type / bit depths, frames without position, orientation or
// spacing, a frame whose orientation or pixel spacing differs from the reference's, a frame
// between the reference's voxels, set pixels outside the reference, overlapping segments (with
// SegmentOverlap::Error), and a SEG that names another series or Frame of Reference than the
// reference's (when the reference carries those UIDs; a reference without them, such as a NIfTI
// file, is used as given and the result says so in its warnings).
DicomSegLabels readDicomSeg(const std::filesystem::path& file, const Volume& reference,
                            const DicomSegReadOptions& options = {});

// Same onto the grid of the series the SEG names in its ReferencedSeriesSequence, found among the
// DICOM files under the SEG's folder (headers only; no image voxel is decoded). When that series
// is not there (or none is named): onto the grid the SEG's frames span (their orientation and
// pixel spacing, slices from the first frame's position to the last, SpacingBetweenSlices or the
// smallest gap apart), and the result's warnings say so.
DicomSegLabels readDicomSeg(const std::filesystem::path& file, const DicomSegReadOptions& options = {});

// Writing (sample data and tests). Frames are given as they go into the file, in that order.
struct DicomSegFrame {
  int segment = 1;                   // Referenced Segment Number
  dvec3 position{0.0};               // Image Position (Patient) of its first pixel, LPS mm
  std::vector<std::uint8_t> pixels;  // rows x columns, row-major: 0/1 (BINARY) or 0..max (FRACTIONAL)
  std::string sourceSopInstanceUid;  // the segmented image's slice (Derivation Image), "" for none
  std::string sourceSopClassUid;
};

struct DicomSegDocument {
  int rows = 0, columns = 0;
  // Shared functional groups: row direction then column direction, and PixelSpacing (between
  // rows, between columns), SliceThickness.
  std::array<double, 6> orientation{1, 0, 0, 0, 1, 0};
  std::array<double, 2> pixelSpacing{1, 1};
  double sliceThickness = 1;
  bool fractional = false;
  std::string fractionalType = "PROBABILITY";  // or "OCCUPANCY"
  int maxFractionalValue = 255;
  std::vector<DicomSegment> segments;  // numbers 1..N in order (the standard requires it)
  std::vector<DicomSegFrame> frames;
  std::string seriesDescription = "Segmentation";
  int seriesNumber = 100;
  std::string uidSeed = "vobj-seg";  // SOP Instance / Series UIDs derive from it (deterministic output)
  // "" takes the source files' (or, without them, one derived from uidSeed).
  std::string frameOfReferenceUid;
};

// Writes `doc` as a SEG at `file`. Patient, study and Frame of Reference come from `sourceFiles`
// (the segmented series, a slice of it is enough), whose series and instances go into the
// ReferencedSeriesSequence. Throws ArgumentError for an inconsistent document, IoError naming
// the file when DCMTK refuses it or the write fails.
void writeDicomSeg(const DicomSegDocument& doc, const std::vector<std::filesystem::path>& sourceFiles,
                   const std::filesystem::path& file);

// A SEG of `labels` (a label volume on the grid of the series in `sourceFiles`, one file per slice
// as writeDicomSeg gets them): `segments` name the label values to store (segment i + 1 holds the
// voxels whose label is values[i]), one frame per slice where that segment has voxels.
void writeDicomSegFromLabels(const Volume& labels, const std::vector<int>& values,
                             std::vector<DicomSegment> segments,
                             const std::vector<std::filesystem::path>& sourceFiles,
                             const std::filesystem::path& file, const std::string& uidSeed = "vobj-seg");

}  // namespace vobj::io
