// One DICOM file's pixel data, in whatever transfer syntax it names: decodeFrames() and the
// volume path (scanDicom, groupDicom, loadPlan). Oracle: a typed error, or exactly the voxels the
// header describes. What a decode may allocate is capped by the header check (the file's bytes,
// a compression ratio, Volume::maxVoxels). A DICOM SEG goes to readDicomSeg() onto a fixed grid
// (the seeds' frames land on it): a typed error, or labels on that grid numbered by its segments.
#include "fuzz_support.h"
#include "vobj/core/error.h"
#include "vobj/io/dicom.h"
#include "vobj/io/dicom_seg.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto path = vobj::fuzz::writeScratch("pixels.dcm", data, size);
  try {
    const vobj::io::DicomFile f = vobj::io::readDicomHeader(path);
    std::vector<std::string> warnings;
    const std::vector<double> v = vobj::io::decodeFrames(f, &warnings);
    // A Siemens mosaic's Rows and Columns are its tiles' (dicom_private.cpp), one tile per image.
    const std::size_t images = f.mosaic ? std::size_t(f.mosaic->tiles) : std::size_t(f.numberOfFrames);
    VOBJ_FUZZ_CHECK(v.size() == std::size_t(f.rows) * std::size_t(f.columns) * images,
                    "decodeFrames gives Rows x Columns x NumberOfFrames (or mosaic tiles) values");
  } catch (const vobj::Error&) {
  }
  try {
    vobj::io::DicomScan scan = vobj::io::scanDicom({path}, 1);
    for (const vobj::io::DicomSeries& s : vobj::io::groupDicom(scan))
      for (const vobj::io::DicomVolumePlan& plan : s.volumes) {
        const vobj::Volume vol = vobj::io::loadPlan(scan, plan, 1);
        VOBJ_FUZZ_CHECK(vol.dims() == plan.dims, "the volume has the plan's dimensions");
      }
  } catch (const vobj::Error&) {
  }
  try {
    if (vobj::io::isDicomSegFile(path)) {
      vobj::dmat4 m = vobj::scaling({0.75, 0.5, 2.0});
      m[3] = vobj::dvec4(-10, -20, 30, 1);
      const vobj::Volume grid({4, 4, 4}, vobj::VoxelType::UInt8, m);
      const vobj::io::DicomSegLabels r = vobj::io::readDicomSeg(path, grid);
      VOBJ_FUZZ_CHECK(r.labels.dims() == grid.dims(), "the labels lie on the reference grid");
      for (std::int64_t i = 0; i < r.labels.voxelCount(); ++i)
        VOBJ_FUZZ_CHECK(r.labels.storedValue(std::size_t(i)) <= double(r.segments.size()),
                        "every label is a Segment Number");
    }
  } catch (const vobj::Error&) {
  }
  return 0;
}
