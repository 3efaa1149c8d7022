// Reading DICOM Segmentation objects onto a reference grid (dicom_seg.h). The header is checked on
// the raw dataset first, so that every refusal names the tag involved; DCMTK's dcmseg then gives
// the frames (unpacked from their bit stream) and their functional groups.
#include <dcmtk/config/osconfig.h>
#include <dcmtk/dcmdata/dcdeftag.h>
#include <dcmtk/dcmdata/dcfilefo.h>
#include <dcmtk/dcmdata/dcsequen.h>
#include <dcmtk/dcmdata/dcuid.h>
#include <dcmtk/dcmdata/dcxfer.h>
#include <dcmtk/dcmfg/fginterface.h>
#include <dcmtk/dcmfg/fgpixmsr.h>
#include <dcmtk/dcmfg/fgplanor.h>
#include <dcmtk/dcmfg/fgplanpo.h>
#include <dcmtk/dcmfg/fgseg.h>
#include <dcmtk/dcmseg/segdoc.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <memory>
#include <set>
#include <span>

#include "dicom_internal.h"
#include "vobj/core/error.h"
#include "vobj/io/dicom.h"
#include "vobj/io/dicom_seg.h"

namespace vobj::io {

namespace {

namespace fs = std::filesystem;

// The grid the frames are mapped onto: a loaded volume's or a series plan's.
struct Grid {
  glm::ivec3 dims{0};
  dmat4 worldFromVoxel{1.0};
  std::string seriesUid, frameOfReferenceUid;
  std::string note;  // said instead of the series check (the SEG's own grid)
};

using detail::fail;
using detail::str;
using detail::tagOf;

std::optional<long> integerOf(DcmItem& item, const DcmTagKey& key) {
  Sint32 si = 0;
  if (item.findAndGetSint32(key, si, 0, OFFalse).good()) return long(si);
  Uint16 u = 0;
  if (item.findAndGetUint16(key, u, 0, OFFalse).good()) return long(u);
  const std::string s = str(item, key);
  if (s.empty()) return std::nullopt;
  char* end = nullptr;
  const long v = std::strtol(s.c_str(), &end, 10);
  if (*end != '\0') return std::nullopt;
  return v;
}

std::string codeMeaning(DcmItem& item, const DcmTagKey& sequence) {
  DcmItem* code = nullptr;
  if (item.findAndGetSequenceItem(sequence, code, 0).good() && code) return str(*code, DCM_CodeMeaning);
  return "";
}

std::string codeOf(DcmItem& item, const DcmTagKey& sequence) {
  DcmItem* code = nullptr;
  if (item.findAndGetSequenceItem(sequence, code, 0).good() && code)
    return str(*code, DCM_CodingSchemeDesignator) + ":" + str(*code, DCM_CodeValue);
  return "";
}

// What the header says, checked before any frame is touched.
struct SegHeader {
  std::string type, fractionalType, seriesUid, frameOfReferenceUid, seriesDescription;
  int rows = 0, columns = 0, frames = 0, maxFractional = 1;
  std::vector<DicomSegment> segments;
  std::vector<std::string> referencedSeries;
  std::vector<std::string> warnings;
};

// withPixels: the dataset was read to its end (else parsing stopped before Pixel Data).
SegHeader checkHeader(DcmDataset& ds, const fs::path& file, bool withPixels) {
  SegHeader h;
  const std::string sop = str(ds, DCM_SOPClassUID);
  if (sop != kSegmentationStorageUid)
    fail(file, DCM_SOPClassUID,
         "not a DICOM Segmentation (SOP class '" + sop + "', expected " + kSegmentationStorageUid + ")");
  h.seriesUid = str(ds, DCM_SeriesInstanceUID);
  h.frameOfReferenceUid = str(ds, DCM_FrameOfReferenceUID);
  h.seriesDescription = str(ds, DCM_SeriesDescription);
  h.type = str(ds, DCM_SegmentationType);
  const long bits = integerOf(ds, DCM_BitsAllocated).value_or(0);
  if (h.type == "BINARY") {
    if (bits != 1)
      fail(file, DCM_BitsAllocated, "a BINARY segmentation has 1 bit per pixel, not " + std::to_string(bits));
  } else if (h.type == "FRACTIONAL") {
    h.fractionalType = str(ds, DCM_SegmentationFractionalType);
    if (h.fractionalType != "PROBABILITY" && h.fractionalType != "OCCUPANCY")
      fail(file, DCM_SegmentationFractionalType,
           "unsupported fractional type '" + h.fractionalType + "' (PROBABILITY or OCCUPANCY)");
    if (bits != 8)
      fail(file, DCM_BitsAllocated,
           "a FRACTIONAL segmentation has 8 bits per pixel, not " + std::to_string(bits));
    const long m = integerOf(ds, DCM_MaximumFractionalValue).value_or(0);
    if (m < 1 || m > 255)
      fail(file, DCM_MaximumFractionalValue, "must be from 1 to 255, is " + std::to_string(m));
    h.maxFractional = int(m);
  } else if (h.type.empty()) {
    fail(file, DCM_SegmentationType, "missing");
  } else {
    fail(file, DCM_SegmentationType, "unsupported segmentation type '" + h.type + "' (BINARY or FRACTIONAL)");
  }
  h.rows = int(integerOf(ds, DCM_Rows).value_or(0));
  h.columns = int(integerOf(ds, DCM_Columns).value_or(0));
  if (h.rows <= 0 || h.columns <= 0) fail(file, DCM_Rows, "Rows and Columns must be positive");

  DcmSequenceOfItems* segs = nullptr;
  if (ds.findAndGetSequence(DCM_SegmentSequence, segs).bad() || !segs || segs->card() == 0)
    fail(file, DCM_SegmentSequence, "missing or empty: the file describes no segment");
  if (segs->card() > 65535) fail(file, DCM_SegmentSequence, "more than 65535 segments");
  for (unsigned long i = 0; i < segs->card(); ++i) {
    DcmItem& item = *segs->getItem(i);
    DicomSegment s;
    const auto n = integerOf(item, DCM_SegmentNumber);
    // PS3.3 C.8.20.4: numbers start at 1 and increase by 1, in sequence order; frames name
    // segments by these numbers, and so does the label volume.
    if (!n || *n != long(i) + 1)
      fail(file, DCM_SegmentNumber,
           "item " + std::to_string(i + 1) + " of (0062,0002) SegmentSequence has Segment Number " +
               (n ? std::to_string(*n) : std::string("(none)")) + ", expected " + std::to_string(i + 1));
    s.number = int(*n);
    s.label = str(item, DCM_SegmentLabel);
    s.description = str(item, DCM_SegmentDescription);
    s.algorithmType = str(item, DCM_SegmentAlgorithmType);
    s.category = codeMeaning(item, DCM_SegmentedPropertyCategoryCodeSequence);
    s.categoryCode = codeOf(item, DCM_SegmentedPropertyCategoryCodeSequence);
    s.type = codeMeaning(item, DCM_SegmentedPropertyTypeCodeSequence);
    s.typeCode = codeOf(item, DCM_SegmentedPropertyTypeCodeSequence);
    h.segments.push_back(std::move(s));
  }

  // NumberOfFrames absent: one frame, as for any image (PS3.3 C.7.6.6).
  const long frames = ds.tagExists(DCM_NumberOfFrames) ? integerOf(ds, DCM_NumberOfFrames).value_or(0) : 1;
  DcmSequenceOfItems* perFrame = nullptr;
  ds.findAndGetSequence(DCM_PerFrameFunctionalGroupsSequence, perFrame);
  if (frames <= 0) fail(file, DCM_NumberOfFrames, "no frames: the segmentation holds no pixel");
  if (!perFrame || long(perFrame->card()) < frames)
    fail(file, DCM_PerFrameFunctionalGroupsSequence,
         std::to_string(perFrame ? perFrame->card() : 0) + " items for " + std::to_string(frames) +
             " frames (NumberOfFrames)");
  if (long(perFrame->card()) > frames) {
    // Item i describes frame i; the items past the last frame describe nothing (a SEG cut to its
    // first frames) and are dropped, so that dcmseg sees as many as there are frames.
    h.warnings.push_back(std::to_string(perFrame->card()) +
                         " items of (5200,9230) PerFrameFunctionalGroupsSequence for " +
                         std::to_string(frames) + " frame(s): the first " + std::to_string(frames) + " used");
    while (long(perFrame->card()) > frames) delete perFrame->remove(perFrame->card() - 1);
  }
  if (!ds.tagExists(DCM_NumberOfFrames)) ds.putAndInsertString(DCM_NumberOfFrames, "1");
  h.frames = int(frames);
  if (withPixels) {
    // Checked before dcmseg reads the frames, which refuses short data without naming the tag.
    const Uint8* data = nullptr;
    unsigned long bytes = 0;
    if (!ds.tagExists(DCM_PixelData)) fail(file, DCM_PixelData, "missing");
    if (ds.findAndGetUint8Array(DCM_PixelData, data, &bytes).bad() || !data)
      fail(file, DCM_PixelData, "unreadable");
    const std::uint64_t needBits = std::uint64_t(h.frames) * std::uint64_t(h.rows) *
                                   std::uint64_t(h.columns) * (h.type == "BINARY" ? 1 : 8);
    if (std::uint64_t(bytes) * 8 < needBits)
      fail(file, DCM_PixelData,
           std::to_string(bytes) + " bytes hold fewer than the " + std::to_string(h.frames) + " frames of " +
               std::to_string(h.rows) + "x" + std::to_string(h.columns) +
               (h.type == "BINARY" ? " bits" : " bytes"));
  }

  DcmSequenceOfItems* refSeries = nullptr;
  if (ds.findAndGetSequence(DCM_ReferencedSeriesSequence, refSeries).good() && refSeries)
    for (unsigned long i = 0; i < refSeries->card(); ++i) {
      const std::string uid = str(*refSeries->getItem(i), DCM_SeriesInstanceUID);
      if (!uid.empty()) h.referencedSeries.push_back(uid);
    }
  return h;
}

struct SegmentationDeleter {
  void operator()(DcmSegmentation* s) const { delete s; }
};

// Where one frame's pixels land: voxel = origin + column * alongColumns + row * alongRows, all
// integer, the two steps signed unit vectors along distinct reference axes.
struct FramePlacement {
  glm::ivec3 origin{0}, alongColumns{0}, alongRows{0};
};

std::string formatPoint(const dvec3& p) {
  char buf[96];
  std::snprintf(buf, sizeof buf, "(%.6g, %.6g, %.6g)", p.x, p.y, p.z);
  return buf;
}

// A signed unit axis within tol of `v` (reference voxel steps per SEG pixel), or a zero vector.
glm::ivec3 unitAxis(const dvec3& v, double tol) {
  for (int a = 0; a < 3; ++a) {
    const int s = v[a] > 0 ? 1 : -1;
    glm::ivec3 u(0);
    u[a] = s;
    if (glm::length(v - dvec3(u)) <= tol) return u;
  }
  return glm::ivec3(0);
}

FramePlacement placeFrame(const fs::path& file, int frame, const dvec3& position,
                          const std::array<double, 6>& orientation, const std::array<double, 2>& spacing,
                          const SegHeader& h, const Grid& grid, double tol) {
  const std::string which = "frame " + std::to_string(frame + 1) + ": ";
  const dvec3 rowDir(orientation[0], orientation[1], orientation[2]),
      colDir(orientation[3], orientation[4], orientation[5]);
  if (!(std::abs(glm::length(rowDir) - 1.0) < 1e-3 && std::abs(glm::length(colDir) - 1.0) < 1e-3 &&
        std::abs(glm::dot(rowDir, colDir)) < 1e-3))
    fail(file, DCM_ImageOrientationPatient, which + "not two orthogonal unit vectors");
  if (!(spacing[0] > 0.0 && spacing[1] > 0.0 && std::isfinite(spacing[0]) && std::isfinite(spacing[1])))
    fail(file, DCM_PixelSpacing, which + "pixel spacing must be positive");
  const dmat4 voxelFromWorld = glm::inverse(grid.worldFromVoxel);
  const dvec3 u0 = transformPoint(voxelFromWorld, position);
  // PixelSpacing: between rows (along the column direction), then between columns.
  const dvec3 ex = dvec3(voxelFromWorld * dvec4(rowDir * spacing[1], 0.0));
  const dvec3 ey = dvec3(voxelFromWorld * dvec4(colDir * spacing[0], 0.0));
  // Orientation first: a frame tilted against the reference cannot be placed by any spacing.
  const auto alongAxis = [](const dvec3& v) {
    const dvec3 a = glm::abs(v);
    const double m = std::max({a.x, a.y, a.z});
    return m > 0.0 && glm::length(v) - m <= 1e-4 * m;
  };
  if (!alongAxis(ex) || !alongAxis(ey))
    fail(file, DCM_ImageOrientationPatient,
         which + "its orientation differs from the reference grid's axes (the frame would need resampling)");
  FramePlacement p;
  p.alongColumns = unitAxis(ex, tol);
  p.alongRows = unitAxis(ey, tol);
  if (p.alongColumns == glm::ivec3(0) || p.alongRows == glm::ivec3(0) || p.alongColumns == p.alongRows ||
      p.alongColumns == -p.alongRows) {
    char buf[160];
    std::snprintf(buf, sizeof buf,
                  "pixel spacing %.6g\\%.6g mm does not match the reference grid's voxels (%.4g, %.4g voxels "
                  "per pixel)",
                  spacing[0], spacing[1], glm::length(ey), glm::length(ex));
    fail(file, DCM_PixelSpacing, which + buf);
  }
  const dvec3 r0 = glm::round(u0);
  // The corners carry the largest deviation of an affine map: within tol there, within tol everywhere.
  double worst = 0.0;
  for (const dvec3 c : {dvec3(0, 0, 0), dvec3(h.columns - 1, 0, 0), dvec3(0, h.rows - 1, 0),
                        dvec3(h.columns - 1, h.rows - 1, 0)}) {
    const dvec3 u = u0 + c.x * ex + c.y * ey;
    const dvec3 d = u - (r0 + c.x * dvec3(p.alongColumns) + c.y * dvec3(p.alongRows));
    worst = std::max({worst, std::abs(d.x), std::abs(d.y), std::abs(d.z)});
  }
  if (!(worst <= tol)) {
    char buf[200];
    std::snprintf(buf, sizeof buf,
                  "at %s lies off the reference grid's voxel centres (%.3g voxels away; tolerance %.3g)",
                  formatPoint(position).c_str(), worst, tol);
    fail(file, DCM_ImagePositionPatient, which + buf);
  }
  if (!(std::abs(r0.x) < 1e9 && std::abs(r0.y) < 1e9 && std::abs(r0.z) < 1e9))
    fail(file, DCM_ImagePositionPatient,
         which + "at " + formatPoint(position) + " lies far outside the reference grid");
  p.origin = glm::ivec3(r0);
  return p;
}

template <class T>
void fillLabels(const fs::path& file, DcmDataset& ds, DcmSegmentation& seg, const SegHeader& h,
                const Grid& grid, const DicomSegReadOptions& o, std::span<T> out) {
  FGInterface& fg = seg.getFunctionalGroups();
  if (seg.getNumberOfFrames() != std::size_t(h.frames))
    fail(file, DCM_NumberOfFrames,
         std::to_string(seg.getNumberOfFrames()) + " frames decoded, NumberOfFrames says " +
             std::to_string(h.frames));
  const std::size_t pixels = std::size_t(h.rows) * std::size_t(h.columns);
  const int threshold = h.type == "FRACTIONAL"
                            ? std::max(1, int(std::ceil(o.fractionalThreshold * h.maxFractional - 1e-9)))
                            : 1;
  const glm::ivec3 n = grid.dims;
  const Uint8* bitStream = nullptr;
  std::vector<Uint8> bits;
  if (h.type == "BINARY") {
    unsigned long bytes = 0;
    if (ds.findAndGetUint8Array(DCM_PixelData, bitStream, &bytes).bad() || !bitStream ||
        std::uint64_t(bytes) * 8 < std::uint64_t(h.frames) * pixels)
      fail(file, DCM_PixelData, "cannot read the frames' bits");
    bits.resize(pixels);
  }
  for (int f = 0; f < h.frames; ++f) {
    const std::string which = "frame " + std::to_string(f + 1) + ": ";
    auto* segFg = dynamic_cast<FGSegmentation*>(fg.get(Uint32(f), DcmFGTypes::EFG_SEGMENTATION));
    Uint16 number = 0;
    if (!segFg || segFg->getReferencedSegmentNumber(number).bad())
      fail(file, DCM_ReferencedSegmentNumber, which + "no Segment Identification Sequence names its segment");
    if (number < 1 || number > h.segments.size())
      fail(file, DCM_ReferencedSegmentNumber,
           which + "segment " + std::to_string(number) + " is not in (0062,0002) SegmentSequence (1 to " +
               std::to_string(h.segments.size()) + ")");
    auto* pos = dynamic_cast<FGPlanePosPatient*>(fg.get(Uint32(f), DcmFGTypes::EFG_PLANEPOSPATIENT));
    dvec3 position(0.0);
    if (!pos || pos->getImagePositionPatient(position.x, position.y, position.z).bad() ||
        !std::isfinite(position.x) || !std::isfinite(position.y) || !std::isfinite(position.z))
      fail(file, DCM_ImagePositionPatient, which + "no Plane Position (Patient)");
    auto* ori =
        dynamic_cast<FGPlaneOrientationPatient*>(fg.get(Uint32(f), DcmFGTypes::EFG_PLANEORIENTPATIENT));
    std::array<double, 6> orientation{};
    if (!ori || ori->getImageOrientationPatient(orientation[0], orientation[1], orientation[2],
                                                orientation[3], orientation[4], orientation[5])
                    .bad())
      fail(file, DCM_ImageOrientationPatient, which + "no Plane Orientation (Patient)");
    auto* measures = dynamic_cast<FGPixelMeasures*>(fg.get(Uint32(f), DcmFGTypes::EFG_PIXELMEASURES));
    std::array<double, 2> spacing{};
    if (!measures || measures->getPixelSpacing(spacing[0], 0).bad() ||
        measures->getPixelSpacing(spacing[1], 1).bad())
      fail(file, DCM_PixelSpacing, which + "no Pixel Measures");

    // 1-bit frames follow each other in one bit stream (PS3.5 8.1.1): frame f starts at bit
    // f x rows x columns, inside a byte when that is not a multiple of 8. DCMTK 3.6.7's dcmseg
    // reads such frames from the wrong bits (docs/dicom.md), so the stream is unpacked here;
    // fractional frames are whole bytes and come from dcmseg.
    const Uint8* px = nullptr;
    if (h.type == "BINARY") {
      const std::size_t first = std::size_t(f) * pixels;
      for (std::size_t i = 0; i < pixels; ++i) {
        const std::size_t b = first + i;
        bits[i] = Uint8((bitStream[b / 8] >> (b % 8)) & 1u);
      }
      px = bits.data();
    } else {
      const DcmIODTypes::Frame* raw = seg.getFrame(std::size_t(f));
      if (!raw || !raw->pixData || raw->length < pixels)
        fail(file, DCM_PixelData, which + "pixel data shorter than Rows x Columns");
      px = raw->pixData;
    }
    bool any = false;
    for (std::size_t i = 0; i < pixels && !any; ++i) any = px[i] >= threshold;
    if (!any) continue;  // an empty frame marks nothing, wherever it lies
    const FramePlacement pl = placeFrame(file, f, position, orientation, spacing, h, grid, o.toleranceVoxels);
    const T label = T(number);
    for (int r = 0; r < h.rows; ++r)
      for (int c = 0; c < h.columns; ++c) {
        if (px[std::size_t(r) * std::size_t(h.columns) + std::size_t(c)] < threshold) continue;
        const glm::ivec3 v = pl.origin + c * pl.alongColumns + r * pl.alongRows;
        if (v.x < 0 || v.y < 0 || v.z < 0 || v.x >= n.x || v.y >= n.y || v.z >= n.z)
          fail(file, DCM_ImagePositionPatient,
               which + "at " + formatPoint(position) + " marks voxel (" + std::to_string(v.x) + ", " +
                   std::to_string(v.y) + ", " + std::to_string(v.z) + "), outside the reference's " +
                   std::to_string(n.x) + "x" + std::to_string(n.y) + "x" + std::to_string(n.z) + " grid");
        T& dst = out[std::size_t(v.x) +
                     std::size_t(n.x) * (std::size_t(v.y) + std::size_t(n.y) * std::size_t(v.z))];
        if (dst == 0 || dst == label) {
          dst = label;
        } else if (o.overlap == SegmentOverlap::HigherNumberWins) {
          dst = std::max(dst, label);
        } else {
          const DicomSegment& a = h.segments[std::size_t(dst) - 1];
          const DicomSegment& b = h.segments[std::size_t(label) - 1];
          fail(file, DCM_SegmentSequence,
               "segments " + std::to_string(a.number) + " '" + a.label + "' and " + std::to_string(b.number) +
                   " '" + b.label + "' overlap at voxel (" + std::to_string(v.x) + ", " +
                   std::to_string(v.y) + ", " + std::to_string(v.z) + ") (" + which +
                   "); a label volume holds one segment per voxel");
        }
      }
  }
}

void checkReferences(const fs::path& file, const SegHeader& h, const Grid& grid,
                     std::vector<std::string>& warnings) {
  if (!h.frameOfReferenceUid.empty() && !grid.frameOfReferenceUid.empty() &&
      h.frameOfReferenceUid != grid.frameOfReferenceUid)
    fail(file, DCM_FrameOfReferenceUID,
         "the segmentation's Frame of Reference " + h.frameOfReferenceUid + " is not the reference image's " +
             grid.frameOfReferenceUid + ": its positions mean other places");
  if (!grid.note.empty()) {
    warnings.push_back(grid.note);
  } else if (grid.seriesUid.empty()) {
    warnings.push_back(
        "the reference grid has no SeriesInstanceUID (a NIfTI file?): the series the segmentation names "
        "was not checked against it");
  } else if (h.referencedSeries.empty()) {
    warnings.push_back(
        "the segmentation names no series in (0008,1115) ReferencedSeriesSequence: mapped onto " +
        grid.seriesUid + " by position alone");
  } else if (std::find(h.referencedSeries.begin(), h.referencedSeries.end(), grid.seriesUid) ==
             h.referencedSeries.end()) {
    fail(file, DCM_ReferencedSeriesSequence,
         "the segmentation segments series " + h.referencedSeries.front() + ", not the reference's series " +
             grid.seriesUid);
  }
}

DicomSegLabels readOnto(const fs::path& file, const Grid& grid, const DicomSegReadOptions& o) {
  detail::registerCodecs();
  if (!(o.toleranceVoxels >= 0.0 && o.toleranceVoxels < 0.5))
    throw ArgumentError("DICOM SEG position tolerance must be from 0 to 0.5 voxel",
                        ErrorContext{file.string()});
  if (!(o.fractionalThreshold > 0.0 && o.fractionalThreshold <= 1.0))
    throw ArgumentError("DICOM SEG fractional threshold must be in (0, 1]", ErrorContext{file.string()});
  const ErrorContext where{file.string()};
  if (!fs::is_regular_file(file)) throw IoError("no such file", where);
  DcmFileFormat ff;
  const OFCondition st = ff.loadFile(file.c_str());
  if (st.bad()) throw DicomError(std::string("unreadable DICOM file: ") + st.text(), where);
  DcmDataset& ds = *ff.getDataset();
  // Compressed pixel data (RLE, deflate) decoded once, so the frames' bits can be read in place.
  if (ds.chooseRepresentation(EXS_LittleEndianExplicit, nullptr).bad() ||
      !ds.canWriteXfer(EXS_LittleEndianExplicit))
    throw DicomError("cannot decode its pixel data (transfer syntax " +
                         std::string(DcmXfer(ds.getOriginalXfer()).getXferName()) + ")",
                     ErrorContext{file.string(), tagOf(DCM_PixelData)});
  const SegHeader h = checkHeader(ds, file, true);
  std::vector<std::string> warnings = h.warnings;
  checkReferences(file, h, grid, warnings);

  DcmSegmentation* raw = nullptr;
  const OFCondition lc = DcmSegmentation::loadDataset(ds, raw);
  std::unique_ptr<DcmSegmentation, SegmentationDeleter> seg(raw);
  if (lc.bad() || !seg)
    throw DicomError(std::string("DCMTK cannot read the segmentation: ") + lc.text(), where);

  const VoxelType type = h.segments.size() <= 255 ? VoxelType::UInt8 : VoxelType::UInt16;
  Volume labels(grid.dims, type, grid.worldFromVoxel);
  if (type == VoxelType::UInt8)
    fillLabels(file, ds, *seg, h, grid, o, labels.voxels<std::uint8_t>());
  else
    fillLabels(file, ds, *seg, h, grid, o, labels.voxels<std::uint16_t>());

  DicomSegLabels out{.labels = std::move(labels),
                     .segments = h.segments,
                     .segmentationType = h.type,
                     .fractionalType = h.fractionalType,
                     .referencedSeriesUids = h.referencedSeries,
                     .frames = h.frames};
  std::vector<std::int64_t> counts(h.segments.size() + 1, 0);
  for (std::int64_t i = 0; i < out.labels.voxelCount(); ++i) {
    const int v = int(out.labels.storedValue(std::size_t(i)));
    if (v > 0 && std::size_t(v) < counts.size()) ++counts[std::size_t(v)];
  }
  VolumeMetadata& md = out.labels.metadata;
  md.modality = "SEG";
  md.seriesInstanceUid = h.seriesUid;
  md.frameOfReferenceUid = h.frameOfReferenceUid;
  md.studyInstanceUid = str(ds, DCM_StudyInstanceUID);
  md.sourcePath = file.string();
  md.valueUnit = "label";
  std::string names;
  for (DicomSegment& s : out.segments) {
    s.voxels = counts[std::size_t(s.number)];
    md.labelNames.push_back(LabelName{.value = s.number, .name = s.label, .description = s.description});
    names += (names.empty() ? "" : ", ") + std::to_string(s.number) + " " + s.label;
  }
  md.seriesDescription = (h.seriesDescription.empty() ? std::string("DICOM SEG") : h.seriesDescription) +
                         " (segments " + names + ")";
  md.warnings = std::move(warnings);
  return out;
}

Grid gridOf(const Volume& v) {
  return Grid{.dims = v.dims(),
              .worldFromVoxel = v.worldFromVoxel(),
              .seriesUid = v.metadata.seriesInstanceUid,
              .frameOfReferenceUid = v.metadata.frameOfReferenceUid,
              .note = ""};
}

std::vector<double> numbers(DcmItem* item, const DcmTagKey& key) {
  std::vector<double> v;
  if (!item) return v;
  for (unsigned long i = 0;; ++i) {
    Float64 x = 0;
    if (item->findAndGetFloat64(key, x, i).bad()) break;
    v.push_back(x);
  }
  return v;
}

// Without the image it segments: the grid its frames span (their orientation and pixel
// spacing; slices from the first position to the last, SpacingBetweenSlices or the smallest gap
// apart). Frames off that grid are errors of the mapping, as on any grid.
Grid ownGrid(const fs::path& file, const std::vector<std::string>& wanted, const fs::path& folder) {
  DcmFileFormat ff;
  if (ff.loadFileUntilTag(file.c_str(), EXS_Unknown, EGL_noChange, 4096, ERM_autoDetect, DCM_PixelData).bad())
    throw DicomError("unreadable DICOM file", ErrorContext{file.string()});
  DcmDataset& ds = *ff.getDataset();
  const SegHeader h = checkHeader(ds, file, false);
  DcmItem* shared = nullptr;
  ds.findAndGetSequenceItem(DCM_SharedFunctionalGroupsSequence, shared, 0);
  DcmSequenceOfItems* perFrame = nullptr;
  ds.findAndGetSequence(DCM_PerFrameFunctionalGroupsSequence, perFrame);
  std::vector<double> o, spacing;
  std::vector<dvec3> positions;
  double between = 0.0;
  for (int f = 0; f < h.frames; ++f) {
    DcmItem* pf = perFrame->getItem(static_cast<unsigned long>(f));
    const std::vector<double> p =
        numbers(detail::functionalGroup(pf, shared, DCM_PlanePositionSequence), DCM_ImagePositionPatient);
    const std::vector<double> fo = numbers(detail::functionalGroup(pf, shared, DCM_PlaneOrientationSequence),
                                           DCM_ImageOrientationPatient);
    DcmItem* measures = detail::functionalGroup(pf, shared, DCM_PixelMeasuresSequence);
    const std::vector<double> fs = numbers(measures, DCM_PixelSpacing);
    const std::string which = "frame " + std::to_string(f + 1) + ": ";
    if (p.size() != 3) fail(file, DCM_ImagePositionPatient, which + "no Plane Position (Patient)");
    if (fo.size() != 6) fail(file, DCM_ImageOrientationPatient, which + "no Plane Orientation (Patient)");
    if (fs.size() != 2 || !(fs[0] > 0.0) || !(fs[1] > 0.0))
      fail(file, DCM_PixelSpacing, which + "no positive Pixel Spacing");
    if (o.empty()) {
      o = fo;
      spacing = fs;
      between = numbers(measures, DCM_SpacingBetweenSlices).empty()
                    ? 0.0
                    : numbers(measures, DCM_SpacingBetweenSlices)[0];
    }
    for (int i = 0; i < 6; ++i)
      if (std::abs(fo[std::size_t(i)] - o[std::size_t(i)]) > 1e-4)
        fail(file, DCM_ImageOrientationPatient,
             which + "another orientation than frame 1's: the frames span no grid");
    positions.emplace_back(p[0], p[1], p[2]);
  }
  const dvec3 r(o[0], o[1], o[2]), c(o[3], o[4], o[5]);
  const dvec3 normal = glm::normalize(glm::cross(r, c));
  std::vector<double> along;
  for (const dvec3& p : positions) along.push_back(glm::dot(p, normal));
  std::sort(along.begin(), along.end());
  along.erase(
      std::unique(along.begin(), along.end(), [](double a, double b) { return std::abs(a - b) < 1e-3; }),
      along.end());
  double step = between > 0.0 ? between : 0.0;
  for (std::size_t i = 1; i < along.size() && !(between > 0.0); ++i)
    step = i == 1 ? along[1] - along[0] : std::min(step, along[i] - along[i - 1]);
  if (!(step > 0.0)) step = 1.0;
  const double slices = along.size() < 2 ? 1.0 : std::round((along.back() - along.front()) / step) + 1.0;
  if (!(slices >= 1.0 && slices <= 65536.0))
    fail(file, DCM_ImagePositionPatient,
         "the frames span " + std::to_string(slices) + " slices: no grid to put them on");
  const dvec3 first =
      positions[std::size_t(std::min_element(positions.begin(), positions.end(),
                                             [&](const dvec3& a, const dvec3& b) {
                                               return glm::dot(a, normal) < glm::dot(b, normal);
                                             }) -
                            positions.begin())];
  dmat4 m(1.0);
  m[0] = dvec4(r * spacing[1], 0.0);
  m[1] = dvec4(c * spacing[0], 0.0);
  m[2] = dvec4(normal * step, 0.0);
  m[3] = dvec4(first, 1.0);
  const std::string why =
      wanted.empty() ? "the segmentation names no series in (0008,1115) ReferencedSeriesSequence"
                     : "the series it segments (" + wanted.front() + ") is not under " + folder.string();
  return Grid{.dims = glm::ivec3(h.columns, h.rows, int(slices)),
              .worldFromVoxel = m,
              .seriesUid = "",
              .frameOfReferenceUid = h.frameOfReferenceUid,
              .note = why + ": the labels lie on the grid the SEG's frames span, not on that image's"};
}
}  // namespace

bool isDicomSegFile(const fs::path& path) {
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) return false;
  const std::uintmax_t size = fs::file_size(path, ec);
  if (ec || !detail::looksLikeDicom(path, size)) return false;
  detail::registerCodecs();
  DcmFileFormat ff;
  if (ff.loadFileUntilTag(path.c_str(), EXS_Unknown, EGL_noChange, 4096, ERM_autoDetect, DCM_SOPInstanceUID)
          .bad())
    return false;
  std::string sop = str(*ff.getDataset(), DCM_SOPClassUID);
  if (sop.empty()) sop = str(*ff.getMetaInfo(), DCM_MediaStorageSOPClassUID);
  return sop == kSegmentationStorageUid;
}

DicomSegLabels readDicomSeg(const fs::path& file, const Volume& reference,
                            const DicomSegReadOptions& options) {
  return readOnto(file, gridOf(reference), options);
}

DicomSegLabels readDicomSeg(const fs::path& file, const DicomSegReadOptions& options) {
  const ErrorContext where{file.string()};
  if (!fs::is_regular_file(file)) throw IoError("no such file", where);
  detail::registerCodecs();
  std::vector<std::string> wanted;
  {
    DcmFileFormat ff;
    if (ff.loadFileUntilTag(file.c_str(), EXS_Unknown, EGL_noChange, 4096, ERM_autoDetect, DCM_PixelData)
            .bad())
      throw DicomError("unreadable DICOM file", where);
    wanted = checkHeader(*ff.getDataset(), file, false).referencedSeries;
  }
  if (wanted.empty())
    throw DicomError(
        "names no series in its ReferencedSeriesSequence: give the image it segments (a scene source's "
        "label_path, vobj scene ghost --labels)",
        ErrorContext{file.string(), tagOf(DCM_ReferencedSeriesSequence)});
  const fs::path folder = file.has_parent_path() ? file.parent_path() : fs::path(".");
  if (wanted.empty()) return readOnto(file, ownGrid(file, wanted, folder), options);
  DicomScan scan = scanDicom({folder});
  const std::vector<DicomSeries> series = groupDicom(scan);
  const DicomSeries* found = nullptr;
  const auto voxels = [](const DicomSeries& s) {
    return s.volumes.empty()
               ? 0
               : std::int64_t(s.volumes.front().dims.x) * s.volumes.front().dims.y * s.volumes.front().dims.z;
  };
  // Stacks of one series (a localizer beside the axial stack): the largest, as load() takes it.
  for (const DicomSeries& s : series)
    if (std::find(wanted.begin(), wanted.end(), s.seriesUid) != wanted.end() &&
        (!found || voxels(s) > voxels(*found)))
      found = &s;
  if (!found || found->volumes.empty()) return readOnto(file, ownGrid(file, wanted, folder), options);
  const DicomVolumePlan& plan = found->volumes.front();
  return readOnto(file,
                  Grid{.dims = plan.dims,
                       .worldFromVoxel = plan.worldFromVoxel,
                       .seriesUid = found->seriesUid,
                       .frameOfReferenceUid = found->frameOfReferenceUid,
                       .note = ""},
                  options);
}

}  // namespace vobj::io
