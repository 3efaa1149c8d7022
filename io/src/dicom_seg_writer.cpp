// Writing DICOM Segmentation objects with DCMTK's dcmseg (dicom_seg.h): the sample data's SEG of
// the CT phantom's labels, and the tests' SEGs of known content.
#include <dcmtk/config/osconfig.h>
#include <dcmtk/dcmdata/dcdeftag.h>
#include <dcmtk/dcmdata/dcfilefo.h>
#include <dcmtk/dcmdata/dcsequen.h>
#include <dcmtk/dcmdata/dcuid.h>
#include <dcmtk/dcmfg/fgderimg.h>
#include <dcmtk/dcmfg/fgfracon.h>
#include <dcmtk/dcmfg/fgpixmsr.h>
#include <dcmtk/dcmfg/fgplanor.h>
#include <dcmtk/dcmfg/fgplanpo.h>
#include <dcmtk/dcmseg/segdoc.h>
#include <dcmtk/dcmseg/segment.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <memory>

#include "dicom_internal.h"
#include "vobj/core/atomic_file.h"
#include "vobj/core/error.h"
#include "vobj/io/dicom_seg.h"
#include "vobj/io/dicom_writer.h"

namespace vobj::io {

namespace {

namespace fs = std::filesystem;

std::string ds(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.10g", v == 0.0 ? 0.0 : v);  // DS holds 16 characters
  return buf;
}

CodeSequenceMacro codeFor(const std::string& code, const std::string& meaning, const char* fallbackMeaning) {
  const auto colon = code.find(':');
  if (code.empty() || colon == std::string::npos)
    return CodeSequenceMacro("0", "99VOBJ", meaning.empty() ? fallbackMeaning : meaning.c_str());
  return CodeSequenceMacro(code.substr(colon + 1).c_str(), code.substr(0, colon).c_str(),
                           meaning.empty() ? fallbackMeaning : meaning.c_str());
}

DcmSegTypes::E_SegmentAlgoType algoType(const std::string& s) {
  if (s == "MANUAL") return DcmSegTypes::SAT_MANUAL;
  if (s == "SEMIAUTOMATIC") return DcmSegTypes::SAT_SEMIAUTOMATIC;
  return DcmSegTypes::SAT_AUTOMATIC;
}

void check(const OFCondition& c, const fs::path& file, const std::string& what) {
  if (c.bad())
    throw IoError("cannot write the segmentation (" + what + "): " + c.text(), ErrorContext{file.string()});
}

struct SourceImage {
  std::string seriesUid, sopClassUid, sopInstanceUid;
};

SourceImage sourceOf(const fs::path& p) {
  DcmFileFormat ff;
  if (ff.loadFileUntilTag(p.c_str(), EXS_Unknown, EGL_noChange, 4096, ERM_autoDetect, DCM_PixelData).bad())
    throw IoError("cannot read the segmented image", ErrorContext{p.string()});
  SourceImage s;
  OFString v;
  if (ff.getDataset()->findAndGetOFString(DCM_SeriesInstanceUID, v).good()) s.seriesUid = v.c_str();
  if (ff.getDataset()->findAndGetOFString(DCM_SOPClassUID, v).good()) s.sopClassUid = v.c_str();
  if (ff.getDataset()->findAndGetOFString(DCM_SOPInstanceUID, v).good()) s.sopInstanceUid = v.c_str();
  return s;
}

struct SegmentationDeleter {
  void operator()(DcmSegmentation* s) const { delete s; }
};

void validate(const DicomSegDocument& doc, const fs::path& file) {
  const ErrorContext where{file.string()};
  if (doc.rows < 1 || doc.columns < 1 || doc.rows > 65535 || doc.columns > 65535)
    throw ArgumentError("writeDicomSeg: rows and columns from 1 to 65535", where);
  if (doc.segments.empty()) throw ArgumentError("writeDicomSeg: no segment", where);
  for (std::size_t i = 0; i < doc.segments.size(); ++i)
    if (doc.segments[i].number != int(i) + 1)
      throw ArgumentError("writeDicomSeg: segment numbers must be 1 to N in order", where);
  if (doc.fractional && (doc.maxFractionalValue < 1 || doc.maxFractionalValue > 255))
    throw ArgumentError("writeDicomSeg: maximum fractional value from 1 to 255", where);
  for (const DicomSegFrame& f : doc.frames) {
    if (f.segment < 1 || f.segment > int(doc.segments.size()))
      throw ArgumentError("writeDicomSeg: a frame names segment " + std::to_string(f.segment), where);
    if (f.pixels.size() != std::size_t(doc.rows) * std::size_t(doc.columns))
      throw ArgumentError("writeDicomSeg: a frame's pixels are not rows x columns", where);
  }
}

using SegmentationPtr = std::unique_ptr<DcmSegmentation, SegmentationDeleter>;

// The segmentation with its patient and study (from the first segmented image), Frame of
// Reference, series and instance.
SegmentationPtr createSegmentation(const DicomSegDocument& doc, const std::vector<fs::path>& sourceFiles,
                                   const fs::path& file) {
  const IODGeneralEquipmentModule::EquipmentInfo equipment("VObjects", "vobj", "1", "vobj::io");
  const ContentIdentificationMacro content("1", "SEGMENTATION", doc.seriesDescription.c_str(), "VObjects");
  DcmSegmentation* raw = nullptr;
  const Uint16 rows = Uint16(doc.rows), cols = Uint16(doc.columns);
  check(doc.fractional ? DcmSegmentation::createFractionalSegmentation(
                             raw, rows, cols,
                             doc.fractionalType == "OCCUPANCY" ? DcmSegTypes::SFT_OCCUPANCY
                                                               : DcmSegTypes::SFT_PROBABILITY,
                             Uint16(doc.maxFractionalValue), equipment, content)
                       : DcmSegmentation::createBinarySegmentation(raw, rows, cols, equipment, content),
        file, "create");
  SegmentationPtr seg(raw);
  if (!sourceFiles.empty())
    check(seg->importFromSourceImage(sourceFiles.front().c_str()), file,
          "patient and study of " + sourceFiles.front().string());
  if (sourceFiles.empty() || !doc.frameOfReferenceUid.empty()) {
    const std::string uid = !doc.frameOfReferenceUid.empty()
                                ? doc.frameOfReferenceUid
                                : deterministicUid(doc.uidSeed + "/frame-of-reference");
    check(seg->getFrameOfReference().setFrameOfReferenceUID(uid.c_str()), file, "FrameOfReferenceUID");
  }

  const std::string seriesUid = deterministicUid(doc.uidSeed + "/series");
  const std::string instanceUid = deterministicUid(doc.uidSeed + "/instance");
  check(seg->getSeries().setSeriesInstanceUID(seriesUid.c_str()), file, "SeriesInstanceUID");
  check(seg->getSeries().setSeriesNumber(std::to_string(doc.seriesNumber).c_str()), file, "SeriesNumber");
  check(seg->getSeries().setSeriesDescription(doc.seriesDescription.c_str()), file, "SeriesDescription");
  check(seg->getSOPCommon().setSOPInstanceUID(instanceUid.c_str()), file, "SOPInstanceUID");

  return seg;
}

void addSegments(DcmSegmentation& seg, const DicomSegDocument& doc, const fs::path& file) {
  for (const DicomSegment& s : doc.segments) {
    DcmSegment* segment = nullptr;
    check(DcmSegment::create(segment, s.label.c_str(),
                             codeFor(s.categoryCode, s.category, "Anatomical Structure"),
                             codeFor(s.typeCode, s.type, s.label.empty() ? "Region" : s.label.c_str()),
                             algoType(s.algorithmType), s.algorithmType == "MANUAL" ? "" : "VObjects"),
          file, "segment " + std::to_string(s.number));
    if (!s.description.empty()) segment->setSegmentDescription(s.description.c_str(), OFFalse);
    Uint16 number = 0;
    const OFCondition ac = seg.addSegment(segment, number);
    if (ac.bad()) delete segment;
    check(ac, file, "segment " + std::to_string(s.number));
    if (number != s.number)
      throw IoError("DCMTK numbered a segment " + std::to_string(number), ErrorContext{file.string()});
  }
}

// Pixel measures and orientation for all frames, the dimensions (segment, then position along
// the slice normal), and every frame with its position and source image.
void addFrames(DcmSegmentation& seg, const DicomSegDocument& doc, const fs::path& file) {
  FGPixelMeasures measures;
  check(measures.setPixelSpacing((ds(doc.pixelSpacing[0]) + "\\" + ds(doc.pixelSpacing[1])).c_str()), file,
        "PixelSpacing");
  check(measures.setSliceThickness(ds(doc.sliceThickness).c_str()), file, "SliceThickness");
  check(seg.addForAllFrames(measures), file, "PixelMeasuresSequence");
  FGPlaneOrientationPatient orientation;
  const auto& o = doc.orientation;
  check(orientation.setImageOrientationPatient(ds(o[0]).c_str(), ds(o[1]).c_str(), ds(o[2]).c_str(),
                                               ds(o[3]).c_str(), ds(o[4]).c_str(), ds(o[5]).c_str()),
        file, "ImageOrientationPatient");
  check(seg.addForAllFrames(orientation), file, "PlaneOrientationSequence");

  // Dimensions: segment, then position along the slice normal (its rank among the frames' positions).
  const std::string dimensionUid = deterministicUid(doc.uidSeed + "/dimensions");
  check(seg.getDimensions().addDimensionIndex(DCM_ReferencedSegmentNumber, dimensionUid.c_str(),
                                              DCM_SegmentIdentificationSequence, "ReferencedSegmentNumber"),
        file, "DimensionIndexSequence");
  check(seg.getDimensions().addDimensionIndex(DCM_ImagePositionPatient, dimensionUid.c_str(),
                                              DCM_PlanePositionSequence, "ImagePositionPatient"),
        file, "DimensionIndexSequence");
  const dvec3 normal = glm::cross(dvec3(o[0], o[1], o[2]), dvec3(o[3], o[4], o[5]));
  std::map<long long, Uint32> rank;  // position along the normal in 1/1000 mm -> index from 1
  for (const DicomSegFrame& f : doc.frames) rank[std::llround(glm::dot(f.position, normal) * 1000.0)] = 0;
  Uint32 next = 1;
  for (auto& [key, r] : rank) r = next++;

  for (const DicomSegFrame& f : doc.frames) {
    FGPlanePosPatient* position = FGPlanePosPatient::createMinimal(
        ds(f.position.x).c_str(), ds(f.position.y).c_str(), ds(f.position.z).c_str());
    FGFrameContent frameContent;
    check(frameContent.setDimensionIndexValues(Uint32(f.segment), 0), file, "DimensionIndexValues");
    check(frameContent.setDimensionIndexValues(rank[std::llround(glm::dot(f.position, normal) * 1000.0)], 1),
          file, "DimensionIndexValues");
    std::unique_ptr<FGPlanePosPatient> positionOwner(position);
    OFVector<FGBase*> groups;
    groups.push_back(position);
    groups.push_back(&frameContent);
    std::unique_ptr<FGDerivationImage> derivation;
    if (!f.sourceSopInstanceUid.empty()) {
      ImageSOPInstanceReferenceMacro ref;
      check(ref.setReferencedSOPClassUID(f.sourceSopClassUid.c_str()), file, "ReferencedSOPClassUID");
      check(ref.setReferencedSOPInstanceUID(f.sourceSopInstanceUid.c_str()), file,
            "ReferencedSOPInstanceUID");
      OFVector<ImageSOPInstanceReferenceMacro> refs;
      refs.push_back(ref);
      derivation.reset(
          DcmSegmentation::createDerivationImageFG(refs, "Segmentation of the referenced slice"));
      if (!derivation)
        throw IoError("cannot write the segmentation (DerivationImageSequence)", ErrorContext{file.string()});
      groups.push_back(derivation.get());
    }
    std::vector<Uint8> pixels(f.pixels.begin(), f.pixels.end());
    check(seg.addFrame(pixels.data(), Uint16(f.segment), groups), file, "frame");
  }
}

void setDates(DcmDataset& out, const fs::path& file) {
  // Deterministic output: times from the segmented study (DCMTK writes the time of writing).
  const auto put = [&](const DcmTagKey& key, const std::string& value) {
    check(out.putAndInsertString(key, value.c_str()), file, "UIDs and dates");
  };
  OFString studyDate, studyTime;
  out.findAndGetOFString(DCM_StudyDate, studyDate);
  out.findAndGetOFString(DCM_StudyTime, studyTime);
  for (const DcmTagKey& k : {DCM_ContentDate, DCM_SeriesDate, DCM_InstanceCreationDate})
    if (out.tagExists(k) || k == DCM_ContentDate) put(k, studyDate.empty() ? "20000101" : studyDate.c_str());
  for (const DcmTagKey& k : {DCM_ContentTime, DCM_SeriesTime, DCM_InstanceCreationTime})
    if (out.tagExists(k) || k == DCM_ContentTime) put(k, studyTime.empty() ? "000000" : studyTime.c_str());
}

void packBinaryFrames(DcmDataset& out, const DicomSegDocument& doc, const fs::path& file) {
  // PS3.5 8.1.1: 1-bit frames follow each other without padding, so a frame of rows x columns
  // not divisible by 8 starts inside a byte. DCMTK 3.6.7 misplaces the bits of such frames (the
  // fifth frame of a 6x5 SEG came out empty), so the bits are packed here, in frame order.
  const std::size_t perFrame = std::size_t(doc.rows) * std::size_t(doc.columns);
  std::vector<Uint8> packed((doc.frames.size() * perFrame + 7) / 8 + 1, 0);
  packed.resize(packed.size() & ~std::size_t(1));  // even length
  std::size_t bit = 0;
  for (const DicomSegFrame& f : doc.frames)
    for (const std::uint8_t v : f.pixels) {
      if (v) packed[bit / 8] |= Uint8(1u << (bit % 8));
      ++bit;
    }
  check(out.putAndInsertUint8Array(DCM_PixelData, packed.data(), static_cast<unsigned long>(packed.size())),
        file, "PixelData");
}

void addReferencedSeries(DcmDataset& out, const std::vector<fs::path>& sourceFiles, const fs::path& file) {
  // PS3.3 C.12.2 Common Instance Reference: the series segmented and its instances.
  out.findAndDeleteElement(DCM_ReferencedSeriesSequence);
  std::map<std::string, std::vector<SourceImage>> bySeries;
  for (const fs::path& p : sourceFiles) {
    SourceImage s = sourceOf(p);
    bySeries[s.seriesUid].push_back(std::move(s));
  }
  for (const auto& [uid, images] : bySeries) {
    DcmItem* item = nullptr;
    check(out.findOrCreateSequenceItem(DCM_ReferencedSeriesSequence, item, -2), file,
          "ReferencedSeriesSequence");
    check(item->putAndInsertString(DCM_SeriesInstanceUID, uid.c_str()), file, "ReferencedSeriesSequence");
    for (const SourceImage& s : images) {
      DcmItem* inst = nullptr;
      check(item->findOrCreateSequenceItem(DCM_ReferencedInstanceSequence, inst, -2), file,
            "ReferencedInstanceSequence");
      check(inst->putAndInsertString(DCM_ReferencedSOPClassUID, s.sopClassUid.c_str()), file,
            "ReferencedInstanceSequence");
      check(inst->putAndInsertString(DCM_ReferencedSOPInstanceUID, s.sopInstanceUid.c_str()), file,
            "ReferencedInstanceSequence");
    }
  }
}

}  // namespace

void writeDicomSeg(const DicomSegDocument& doc, const std::vector<fs::path>& sourceFiles,
                   const fs::path& file) {
  validate(doc, file);
  detail::registerCodecs();
  const SegmentationPtr seg = createSegmentation(doc, sourceFiles, file);
  addSegments(*seg, doc, file);
  addFrames(*seg, doc, file);
  DcmFileFormat ff;
  DcmDataset& out = *ff.getDataset();
  check(seg->writeDataset(out), file, "dataset");
  setDates(out, file);
  if (!doc.fractional) packBinaryFrames(out, doc, file);
  if (!sourceFiles.empty()) addReferencedSeries(out, sourceFiles, file);
  writeFileAtomically(file, [&](const fs::path& tmp) {
    const OFCondition sc =
        ff.saveFile(tmp.c_str(), EXS_LittleEndianExplicit, EET_ExplicitLength, EGL_recalcGL, EPD_noChange);
    if (sc.bad())
      throw IoError(std::string("cannot write DICOM file: ") + sc.text(), ErrorContext{file.string()});
  });
}

void writeDicomSegFromLabels(const Volume& labels, const std::vector<int>& values,
                             std::vector<DicomSegment> segments, const std::vector<fs::path>& sourceFiles,
                             const fs::path& file, const std::string& uidSeed) {
  detail::registerCodecs();  // quiets DCMTK's log before the source headers are read
  const ErrorContext where{file.string()};
  if (values.size() != segments.size())
    throw ArgumentError("writeDicomSegFromLabels: one segment per label value", where);
  const glm::ivec3 n = labels.dims();
  if (!sourceFiles.empty() && int(sourceFiles.size()) != n.z)
    throw ArgumentError("writeDicomSegFromLabels: one source file per slice", where);
  const dmat4& m = labels.worldFromVoxel();
  const dvec3 spacing = labels.spacing();
  DicomSegDocument doc;
  doc.rows = n.y;
  doc.columns = n.x;
  const dvec3 rowDir = dvec3(m[0]) / spacing.x, colDir = dvec3(m[1]) / spacing.y;
  doc.orientation = {rowDir.x, rowDir.y, rowDir.z, colDir.x, colDir.y, colDir.z};
  doc.pixelSpacing = {spacing.y, spacing.x};
  doc.sliceThickness = std::abs(glm::dot(dvec3(m[2]), glm::normalize(glm::cross(rowDir, colDir))));
  doc.uidSeed = uidSeed;
  for (std::size_t i = 0; i < segments.size(); ++i) segments[i].number = int(i) + 1;
  doc.segments = std::move(segments);
  std::vector<SourceImage> sources;
  for (const fs::path& p : sourceFiles) sources.push_back(sourceOf(p));
  const std::size_t plane = std::size_t(n.x) * std::size_t(n.y);
  for (std::size_t s = 0; s < values.size(); ++s)
    for (int k = 0; k < n.z; ++k) {
      DicomSegFrame f;
      f.segment = int(s) + 1;
      f.position = labels.worldPosition(dvec3(0, 0, k));
      f.pixels.assign(plane, 0);
      bool any = false;
      for (std::size_t i = 0; i < plane; ++i)
        if (int(labels.storedValue(plane * std::size_t(k) + i)) == values[s]) {
          f.pixels[i] = 1;
          any = true;
        }
      if (!any) continue;
      if (!sources.empty()) {
        f.sourceSopInstanceUid = sources[std::size_t(k)].sopInstanceUid;
        f.sourceSopClassUid = sources[std::size_t(k)].sopClassUid;
      }
      doc.frames.push_back(std::move(f));
    }
  if (doc.frames.empty())
    throw ArgumentError("writeDicomSegFromLabels: no voxel has any of the label values", where);
  writeDicomSeg(doc, sourceFiles, file);
}

}  // namespace vobj::io
