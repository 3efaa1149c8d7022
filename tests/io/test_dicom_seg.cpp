// DICOM SEG onto a reference grid: SEGs of known content written with DCMTK's dcmseg (through
// vobj::io::writeDicomSeg), read back onto small synthetic grids, and every voxel compared with
// the truth. Bad input is edited into otherwise valid files with DCMTK and must be a DicomError
// naming the file and the tag.
#include <gtest/gtest.h>

#include <dcmtk/config/osconfig.h>
#include <dcmtk/dcmdata/dcdeftag.h>
#include <dcmtk/dcmdata/dcfilefo.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <random>

#include "test_data.h"
#include "test_dicom_synth.h"
#include "vobj/core/error.h"
#include "vobj/io/dicom.h"
#include "vobj/io/dicom_seg.h"
#include "vobj/io/dicom_writer.h"
#include "vobj/io/load.h"
#include "vobj/io/nifti.h"

using namespace vobj;
using namespace vobj::io;
using vobj::test::freshDir;

namespace {

// 6 x 5 x 7 voxels, anisotropic, away from the origin, optionally rotated about z: 30 pixels per
// frame, so a SEG's 1-bit frames do not start on byte boundaries.
const dvec3 kGridSpacing{0.8, 0.9, 2.5};
Volume referenceGrid(double degrees = 0.0) {
  dmat4 m = rotation(dvec3(0, 0, 1), degrees) * scaling(kGridSpacing);
  m[3] = dvec4(-12.5, 30.25, -101.0, 1.0);
  return Volume({6, 5, 7}, VoxelType::UInt8, m);
}

// Truth: segment 1 a box, segment 2 one voxel, segment 3 two voxels on the last slice.
std::vector<int> truthLabels(const Volume& g) {
  const glm::ivec3 n = g.dims();
  std::vector<int> t(std::size_t(g.voxelCount()), 0);
  for (int k = 2; k <= 4; ++k)
    for (int j = 2; j <= 3; ++j)
      for (int i = 1; i <= 3; ++i) t[g.index(i, j, k)] = 1;
  t[g.index(5, 0, 6)] = 2;
  t[g.index(0, 4, 6)] = 3;
  t[g.index(1, 4, 6)] = 3;
  EXPECT_EQ(n, glm::ivec3(6, 5, 7));
  return t;
}

std::vector<DicomSegment> threeSegments() {
  std::vector<DicomSegment> s(3);
  const char* labels[3] = {"Liver", "Nodule", "Vessel"};
  const char* algorithms[3] = {"MANUAL", "AUTOMATIC", "SEMIAUTOMATIC"};
  for (int i = 0; i < 3; ++i) {
    s[std::size_t(i)].number = i + 1;
    s[std::size_t(i)].label = labels[i];
    s[std::size_t(i)].algorithmType = algorithms[i];
  }
  s[0].description = "the liver";
  s[0].type = "Liver";
  s[0].typeCode = "SCT:10200004";
  return s;
}

// A SEG document of `truth` on referenceGrid(degrees): one frame per segment and slice holding it
// (a subset of the slices), in shuffled order. The frame geometry is the grid's as stated by
// referenceGrid: rows along x turned by `degrees` about z, columns along y turned alike.
DicomSegDocument documentOf(double degrees, const std::vector<int>& truth, unsigned shuffleSeed = 7) {
  const Volume g = referenceGrid(degrees);
  const glm::ivec3 n = g.dims();
  const double cosA = std::cos(glm::radians(degrees)), sinA = std::sin(glm::radians(degrees));
  DicomSegDocument doc;
  doc.rows = n.y;
  doc.columns = n.x;
  doc.orientation = {cosA, sinA, 0.0, -sinA, cosA, 0.0};
  doc.pixelSpacing = {kGridSpacing.y, kGridSpacing.x};
  doc.sliceThickness = kGridSpacing.z;
  doc.segments = threeSegments();
  for (int s = 1; s <= 3; ++s)
    for (int k = 0; k < n.z; ++k) {
      DicomSegFrame f;
      f.segment = s;
      f.position = g.worldPosition(dvec3(0, 0, k));
      f.pixels.assign(std::size_t(n.x * n.y), 0);
      bool any = false;
      for (int j = 0; j < n.y; ++j)
        for (int i = 0; i < n.x; ++i)
          if (truth[g.index(i, j, k)] == s) {
            f.pixels[std::size_t(j * n.x + i)] = 1;
            any = true;
          }
      if (any) doc.frames.push_back(std::move(f));
    }
  std::mt19937 rng(shuffleSeed);
  std::shuffle(doc.frames.begin(), doc.frames.end(), rng);
  return doc;
}

void expectLabels(const Volume& labels, const Volume& g, const std::vector<int>& truth) {
  ASSERT_EQ(labels.dims(), g.dims());
  EXPECT_EQ(labels.worldFromVoxel(), g.worldFromVoxel());
  const glm::ivec3 n = g.dims();
  int wrong = 0;
  for (int k = 0; k < n.z; ++k)
    for (int j = 0; j < n.y; ++j)
      for (int i = 0; i < n.x; ++i)
        if (int(labels.value(i, j, k)) != truth[g.index(i, j, k)]) {
          if (++wrong < 5)
            ADD_FAILURE() << "voxel " << i << "," << j << "," << k << ": " << labels.value(i, j, k)
                          << " instead of " << truth[g.index(i, j, k)];
        }
  EXPECT_EQ(wrong, 0);
}

void edit(const std::filesystem::path& file, const std::function<void(DcmDataset&)>& change) {
  DcmFileFormat ff;
  ASSERT_TRUE(ff.loadFile(file.c_str()).good());
  change(*ff.getDataset());
  ASSERT_TRUE(ff.saveFile(file.c_str(), EXS_LittleEndianExplicit).good());
}

// The DicomError of reading `file` onto `g`; fails the test when there is none.
std::string errorOf(const std::filesystem::path& file, const Volume& g, const std::string& tag,
                    const DicomSegReadOptions& o = {}) {
  try {
    io::readDicomSeg(file, g, o);
  } catch (const DicomError& e) {
    EXPECT_EQ(e.context().path, file.string()) << e.what();
    EXPECT_EQ(e.context().tag, tag) << e.what();
    return e.what();
  } catch (const std::exception& e) {
    ADD_FAILURE() << "not a DicomError: " << e.what();
    return "";
  }
  ADD_FAILURE() << "no error for " << file;
  return "";
}

bool has(const std::string& s, const std::string& part) {
  return s.find(part) != std::string::npos;
}

}  // namespace

TEST(DicomSeg, ShuffledFramesOfSomeSlicesLabelExactlyTheirVoxels) {
  const auto dir = freshDir("seg_shuffled");
  const Volume g = referenceGrid();
  const std::vector<int> truth = truthLabels(g);
  const DicomSegDocument doc = documentOf(0.0, truth);
  ASSERT_EQ(doc.frames.size(), 3u + 1u + 1u) << "frames only where a segment has voxels";
  io::writeDicomSeg(doc, {}, dir / "seg.dcm");
  ASSERT_TRUE(io::isDicomSegFile(dir / "seg.dcm"));
  const DicomSegLabels r = io::readDicomSeg(dir / "seg.dcm", g);
  expectLabels(r.labels, g, truth);
  EXPECT_EQ(r.segmentationType, "BINARY");
  EXPECT_EQ(r.frames, 5);
  ASSERT_EQ(r.segments.size(), 3u);
  EXPECT_EQ(r.segments[0].label, "Liver");
  EXPECT_EQ(r.segments[0].description, "the liver");
  EXPECT_EQ(r.segments[0].algorithmType, "MANUAL");
  EXPECT_EQ(r.segments[0].typeCode, "SCT:10200004");
  EXPECT_EQ(r.segments[0].voxels, 18);
  EXPECT_EQ(r.segments[1].voxels, 1);
  EXPECT_EQ(r.segments[2].voxels, 2);
  ASSERT_EQ(r.labels.metadata.labelNames.size(), 3u);
  EXPECT_EQ(r.labels.metadata.labelNames[1].value, 2);
  EXPECT_EQ(r.labels.metadata.labelNames[1].name, "Nodule");
  EXPECT_EQ(r.labels.metadata.modality, "SEG");
  // Another shuffle of the same frames gives the same volume.
  io::writeDicomSeg(documentOf(0.0, truth, 12345), {}, dir / "seg2.dcm");
  expectLabels(io::readDicomSeg(dir / "seg2.dcm", g).labels, g, truth);
}

// A rotated grid and a SEG whose rows run the other way (first pixel at the far column): both map
// pixel for pixel, nothing is resampled.
TEST(DicomSeg, RotatedGridAndReversedRowsMapExactly) {
  const auto dir = freshDir("seg_rotated");
  const Volume g = referenceGrid(30.0);
  const std::vector<int> truth = truthLabels(g);
  io::writeDicomSeg(documentOf(30.0, truth), {}, dir / "seg.dcm");
  expectLabels(io::readDicomSeg(dir / "seg.dcm", g).labels, g, truth);

  DicomSegDocument flipped = documentOf(30.0, truth);
  for (double& v : std::span(flipped.orientation).first(3)) v = -v;
  const int nx = g.dims().x, ny = g.dims().y;
  for (DicomSegFrame& f : flipped.frames) {
    const int k = int(std::lround(dvec3(g.voxelFromWorld() * dvec4(f.position, 1.0)).z));
    f.position = g.worldPosition(dvec3(nx - 1, 0, k));
    std::vector<std::uint8_t> p(f.pixels.size());
    for (int j = 0; j < ny; ++j)
      for (int i = 0; i < nx; ++i) p[std::size_t(j * nx + (nx - 1 - i))] = f.pixels[std::size_t(j * nx + i)];
    f.pixels = p;
  }
  io::writeDicomSeg(flipped, {}, dir / "flipped.dcm");
  expectLabels(io::readDicomSeg(dir / "flipped.dcm", g).labels, g, truth);
}

TEST(DicomSeg, FractionalSegmentsAreThresholded) {
  const auto dir = freshDir("seg_fractional");
  const Volume g = referenceGrid();
  DicomSegDocument doc = documentOf(0.0, truthLabels(g));
  doc.fractional = true;
  doc.maxFractionalValue = 200;
  doc.segments.resize(1);
  doc.frames.clear();
  DicomSegFrame f;
  f.segment = 1;
  f.position = g.worldPosition(dvec3(0, 0, 3));
  f.pixels.assign(30, 0);
  f.pixels[0] = 200;  // 1.0
  f.pixels[7] = 100;  // 0.5: in at the default threshold
  f.pixels[8] = 99;   // just below
  f.pixels[29] = 40;  // 0.2
  doc.frames.push_back(f);
  io::writeDicomSeg(doc, {}, dir / "fractional.dcm");
  const DicomSegLabels r = io::readDicomSeg(dir / "fractional.dcm", g);
  EXPECT_EQ(r.segmentationType, "FRACTIONAL");
  EXPECT_EQ(r.fractionalType, "PROBABILITY");
  EXPECT_EQ(r.segments[0].voxels, 2);
  EXPECT_EQ(r.labels.value(0, 0, 3), 1);
  EXPECT_EQ(r.labels.value(1, 1, 3), 1);
  EXPECT_EQ(r.labels.value(2, 1, 3), 0);
  EXPECT_EQ(r.labels.value(5, 4, 3), 0);
  const DicomSegLabels low = io::readDicomSeg(dir / "fractional.dcm", g, {.fractionalThreshold = 0.2});
  EXPECT_EQ(low.segments[0].voxels, 4);
  EXPECT_EQ(low.labels.value(5, 4, 3), 1);

  doc.fractionalType = "OCCUPANCY";
  io::writeDicomSeg(doc, {}, dir / "occupancy.dcm");
  EXPECT_EQ(io::readDicomSeg(dir / "occupancy.dcm", g).fractionalType, "OCCUPANCY");
  edit(dir / "occupancy.dcm",
       [](DcmDataset& ds) { ds.putAndInsertString(DCM_SegmentationFractionalType, "CERTAINTY"); });
  EXPECT_TRUE(has(errorOf(dir / "occupancy.dcm", g, "(0062,0010) SegmentationFractionalType"),
                  "unsupported fractional type 'CERTAINTY'"));
}

TEST(DicomSeg, FramesOffTheGridAreTypedErrors) {
  const auto dir = freshDir("seg_off_grid");
  const Volume g = referenceGrid();
  const std::vector<int> truth = truthLabels(g);
  const DicomSegDocument base = documentOf(0.0, truth);
  const dvec3 normal(0, 0, 1);

  DicomSegDocument between = base;
  between.frames[2].position += 0.5 * 2.5 * normal;  // half way to the next slice
  io::writeDicomSeg(between, {}, dir / "between.dcm");
  EXPECT_TRUE(
      has(errorOf(dir / "between.dcm", g, "(0020,0032) ImagePositionPatient"), "off the reference grid"));

  DicomSegDocument shifted = base;
  shifted.frames[0].position += dvec3(0.8 * 0.3, 0, 0);  // a third of a column
  io::writeDicomSeg(shifted, {}, dir / "shifted.dcm");
  EXPECT_TRUE(has(errorOf(dir / "shifted.dcm", g, "(0020,0032) ImagePositionPatient"), "0.3 voxels away"));
  // Within a loose tolerance the same frame is placed on its voxels.
  EXPECT_NO_THROW(io::readDicomSeg(dir / "shifted.dcm", g, {.toleranceVoxels = 0.35}));

  DicomSegDocument outside = base;
  for (DicomSegFrame& f : outside.frames) f.position += 3 * 2.5 * normal;  // slices 5 and 6 move to 8 and 9
  io::writeDicomSeg(outside, {}, dir / "outside.dcm");
  EXPECT_TRUE(has(errorOf(dir / "outside.dcm", g, "(0020,0032) ImagePositionPatient"),
                  "outside the reference's 6x5x7 grid"));

  DicomSegDocument tilted = base;
  const double a = glm::radians(10.0);
  tilted.orientation = {std::cos(a), std::sin(a), 0, -std::sin(a), std::cos(a), 0};
  io::writeDicomSeg(tilted, {}, dir / "tilted.dcm");
  EXPECT_TRUE(
      has(errorOf(dir / "tilted.dcm", g, "(0020,0037) ImageOrientationPatient"), "orientation differs"));

  DicomSegDocument finer = base;
  finer.pixelSpacing = {0.45, 0.4};
  io::writeDicomSeg(finer, {}, dir / "finer.dcm");
  EXPECT_TRUE(has(errorOf(dir / "finer.dcm", g, "(0028,0030) PixelSpacing"),
                  "does not match the reference grid's voxels"));

  // An empty frame marks nothing, wherever it lies.
  DicomSegDocument empty = base;
  DicomSegFrame nothing = base.frames[0];
  std::fill(nothing.pixels.begin(), nothing.pixels.end(), 0);
  nothing.position += dvec3(100, 0, 0.3);
  empty.frames.push_back(nothing);
  io::writeDicomSeg(empty, {}, dir / "empty_frame.dcm");
  expectLabels(io::readDicomSeg(dir / "empty_frame.dcm", g).labels, g, truth);
}

TEST(DicomSeg, OverlappingSegmentsAreAnErrorOrTheHigherNumberWins) {
  const auto dir = freshDir("seg_overlap");
  const Volume g = referenceGrid();
  std::vector<int> truth = truthLabels(g);
  DicomSegDocument doc = documentOf(0.0, truth);
  DicomSegFrame over;
  over.segment = 2;
  over.position = g.worldPosition(dvec3(0, 0, 3));
  over.pixels.assign(30, 0);
  over.pixels[std::size_t(2 * 6 + 2)] = 1;  // voxel (2, 2, 3): inside segment 1's box
  doc.frames.push_back(over);
  io::writeDicomSeg(doc, {}, dir / "overlap.dcm");
  const std::string e = errorOf(dir / "overlap.dcm", g, "(0062,0002) SegmentSequence");
  EXPECT_TRUE(has(e, "segments 1 'Liver' and 2 'Nodule' overlap at voxel (2, 2, 3)")) << e;
  const DicomSegLabels r =
      io::readDicomSeg(dir / "overlap.dcm", g, {.overlap = SegmentOverlap::HigherNumberWins});
  truth[g.index(2, 2, 3)] = 2;
  expectLabels(r.labels, g, truth);
}

TEST(DicomSeg, BrokenHeadersAreTypedErrorsNamingTheTag) {
  const auto dir = freshDir("seg_headers");
  const Volume g = referenceGrid();
  const DicomSegDocument doc = documentOf(0.0, truthLabels(g));
  const auto fresh = [&](const char* name) {
    io::writeDicomSeg(doc, {}, dir / name);
    return dir / name;
  };
  const auto noSegments = fresh("no_segments.dcm");
  edit(noSegments, [](DcmDataset& ds) { ds.findAndDeleteElement(DCM_SegmentSequence); });
  EXPECT_TRUE(has(errorOf(noSegments, g, "(0062,0002) SegmentSequence"), "describes no segment"));

  const auto noFrames = fresh("no_frames.dcm");
  edit(noFrames, [](DcmDataset& ds) { ds.putAndInsertString(DCM_NumberOfFrames, "0"); });
  EXPECT_TRUE(has(errorOf(noFrames, g, "(0028,0008) NumberOfFrames"), "no frames"));

  const auto labelmap = fresh("labelmap.dcm");
  edit(labelmap, [](DcmDataset& ds) { ds.putAndInsertString(DCM_SegmentationType, "LABELMAP"); });
  EXPECT_TRUE(
      has(errorOf(labelmap, g, "(0062,0001) SegmentationType"), "unsupported segmentation type 'LABELMAP'"));

  const auto numbering = fresh("numbering.dcm");
  edit(numbering, [](DcmDataset& ds) {
    DcmItem* item = nullptr;
    ds.findAndGetSequenceItem(DCM_SegmentSequence, item, 1);
    item->putAndInsertUint16(DCM_SegmentNumber, 7);
  });
  EXPECT_TRUE(has(errorOf(numbering, g, "(0062,0004) SegmentNumber"),
                  "item 2 of (0062,0002) SegmentSequence has Segment Number 7"));

  const auto noPosition = fresh("no_position.dcm");
  edit(noPosition, [](DcmDataset& ds) {
    DcmItem* frame = nullptr;
    ds.findAndGetSequenceItem(DCM_PerFrameFunctionalGroupsSequence, frame, 1);
    frame->findAndDeleteElement(DCM_PlanePositionSequence);
  });
  EXPECT_TRUE(has(errorOf(noPosition, g, "(0020,0032) ImagePositionPatient"), "frame 2: no Plane Position"));

  const auto shortBits = fresh("short_bits.dcm");
  edit(shortBits, [](DcmDataset& ds) {
    const Uint8 two[2] = {0xff, 0xff};
    ds.putAndInsertUint8Array(DCM_PixelData, two, 2);
  });
  EXPECT_TRUE(
      has(errorOf(shortBits, g, "(7FE0,0010) PixelData"), "hold fewer than the 5 frames of 5x6 bits"));

  // A CT slice is no segmentation.
  {
    vobj::test::SynthSlice s;
    vobj::test::writeFile(dir / "ct.dcm", vobj::test::synthDicomBytes(s));
    EXPECT_FALSE(io::isDicomSegFile(dir / "ct.dcm"));
    EXPECT_TRUE(has(errorOf(dir / "ct.dcm", g, "(0008,0016) SOPClassUID"), "not a DICOM Segmentation"));
  }
}

// The series a SEG segments: found beside it, checked against the reference, and the SEG is
// never mistaken for an image of its own.
TEST(DicomSeg, TheReferencedSeriesIsFoundAndChecked) {
  const auto dir = freshDir("seg_series");
  Volume ct = referenceGrid(30.0);
  ct.metadata.modality = "CT";
  const std::vector<int> truth = truthLabels(ct);
  io::DicomSeriesParams p;
  p.uidSeed = "seg-series-test";
  const auto files = io::writeDicomSeries(ct, dir / "ct", p);
  const std::vector<int> values{1, 2, 3};
  io::writeDicomSegFromLabels(
      [&] {
        Volume l = ct;
        for (std::int64_t i = 0; i < l.voxelCount(); ++i)
          l.setStoredValue(std::size_t(i), truth[std::size_t(i)]);
        return l;
      }(),
      values, threeSegments(), files, dir / "seg.dcm", "seg-series-test/seg");
  const Volume loadedCt = io::loadOne(dir / "ct");
  const DicomSegLabels onCt = io::readDicomSeg(dir / "seg.dcm", loadedCt);
  ASSERT_EQ(onCt.referencedSeriesUids.size(), 1u);
  EXPECT_EQ(onCt.referencedSeriesUids[0], loadedCt.metadata.seriesInstanceUid);
  EXPECT_EQ(onCt.labels.metadata.frameOfReferenceUid, loadedCt.metadata.frameOfReferenceUid);
  EXPECT_TRUE(onCt.labels.metadata.warnings.empty());
  expectLabels(onCt.labels, loadedCt, truth);

  // Found by itself under its folder (io::load of the SEG file), and through loadLabels.
  const Volume found = io::loadOne(dir / "seg.dcm");
  expectLabels(found, loadedCt, truth);
  expectLabels(io::loadLabels(dir / "seg.dcm", loadedCt), loadedCt, truth);
  // The folder holding both loads the CT; the SEG is a problem of the scan, not a second series.
  const Volume folder = io::loadOne(dir);
  EXPECT_EQ(folder.metadata.seriesInstanceUid, loadedCt.metadata.seriesInstanceUid);
  io::DicomScan scan = io::scanDicom({dir});
  ASSERT_EQ(scan.problems.size(), 1u);
  EXPECT_EQ(scan.problems[0].tag, "(0008,0016) SOPClassUID");

  Volume other = loadedCt;
  other.metadata.seriesInstanceUid = "1.2.3.999";
  EXPECT_TRUE(has(errorOf(dir / "seg.dcm", other, "(0008,1115) ReferencedSeriesSequence"),
                  "not the reference's series 1.2.3.999"));
  Volume otherFrame = loadedCt;
  otherFrame.metadata.frameOfReferenceUid = "1.2.3.998";
  EXPECT_TRUE(has(errorOf(dir / "seg.dcm", otherFrame, "(0020,0052) FrameOfReferenceUID"),
                  "is not the reference image's 1.2.3.998"));
  // A reference without UIDs (a NIfTI file) is used as given, with a warning.
  Volume bare = loadedCt;
  bare.metadata.seriesInstanceUid.clear();
  bare.metadata.frameOfReferenceUid.clear();
  const DicomSegLabels onBare = io::readDicomSeg(dir / "seg.dcm", bare);
  ASSERT_EQ(onBare.labels.metadata.warnings.size(), 1u);
  EXPECT_TRUE(has(onBare.labels.metadata.warnings[0], "no SeriesInstanceUID"));

  // Without the series beside it: on the grid its frames span (slices 2 to 6 of the CT, 2.5 mm
  // apart), with a warning naming the series.
  std::filesystem::create_directories(dir / "alone");
  std::filesystem::copy_file(dir / "seg.dcm", dir / "alone" / "seg.dcm");
  const Volume alone = io::loadOne(dir / "alone" / "seg.dcm");
  ASSERT_EQ(alone.dims(), glm::ivec3(6, 5, 5));
  ASSERT_EQ(alone.metadata.warnings.size(), 1u);
  EXPECT_TRUE(has(alone.metadata.warnings[0], loadedCt.metadata.seriesInstanceUid))
      << alone.metadata.warnings[0];
  for (int k = 0; k < 5; ++k)
    for (int j = 0; j < 5; ++j)
      for (int i = 0; i < 6; ++i) {
        EXPECT_EQ(int(alone.value(i, j, k)), truth[loadedCt.index(i, j, k + 2)]) << i << "," << j << "," << k;
        EXPECT_LT(
            glm::length(alone.worldPosition(dvec3(i, j, k)) - loadedCt.worldPosition(dvec3(i, j, k + 2))),
            1e-6);
      }
}

// The sample data's SEG of the CT torso phantom equals its NIfTI labels, organ for organ.
TEST(DicomSeg, PhantomSegMatchesTheNiftiLabels) {
  const auto dir = vobj::test::sampleData("phantoms");
  VOBJ_REQUIRE_DIR(dir / "ct_seg.dcm");
  const Volume ct = io::loadOne(dir / "ct");
  const DicomSegLabels seg = io::readDicomSeg(dir / "ct_seg.dcm", ct);
  const Volume nifti = io::loadOne(dir / "ct_labels.nii.gz");
  ASSERT_EQ(nifti.dims(), seg.labels.dims());
  ASSERT_FALSE(seg.segments.empty());
  // Segment i + 1 holds the NIfTI label named in its description ("label 3 of ct_labels.nii.gz").
  std::vector<int> niftiLabel;
  for (const DicomSegment& s : seg.segments) {
    const auto at = s.description.find("label ");
    ASSERT_NE(at, std::string::npos) << s.description;
    niftiLabel.push_back(std::stoi(s.description.substr(at + 6)));
  }
  std::int64_t mismatches = 0;
  for (std::int64_t i = 0; i < nifti.voxelCount(); ++i) {
    const int l = int(nifti.storedValue(std::size_t(i))), s = int(seg.labels.storedValue(std::size_t(i)));
    const int expected = [&] {
      for (std::size_t k = 0; k < niftiLabel.size(); ++k)
        if (niftiLabel[k] == l) return int(k) + 1;
      return 0;
    }();
    mismatches += s != expected;
  }
  EXPECT_EQ(mismatches, 0);
}

// A real SEG from ../shared/data, when there is one: it reads onto the series it names.
TEST(DicomSeg, SharedDataSegReadsOntoItsSeries) {
  const auto data = vobj::test::sharedData();
  VOBJ_REQUIRE_DIR(data);
  std::vector<std::filesystem::path> segs;
  for (const auto& e : std::filesystem::recursive_directory_iterator(data))
    if (e.is_regular_file() && io::isDicomSegFile(e.path())) segs.push_back(e.path());
  if (segs.empty()) GTEST_SKIP() << "no DICOM SEG file under " << data;
  for (const auto& s : segs) {
    const DicomSegLabels r = io::readDicomSeg(s);
    std::int64_t voxels = 0;
    for (const DicomSegment& seg : r.segments) voxels += seg.voxels;
    EXPECT_GT(voxels, 0) << s;
  }
}
