// One DICOM file's header to our metadata (readDicomHeader, and scanDicom as a folder scan sees
// the file). Oracle: a typed error, or a DicomFile whose fields obey the rules the decoders and
// the series assembly rely on.
#include <cmath>

#include "fuzz_support.h"
#include "vobj/core/error.h"
#include "vobj/io/dicom.h"

namespace {

void checkFile(const vobj::io::DicomFile& f) {
  VOBJ_FUZZ_CHECK(f.rows > 0 && f.columns > 0 && f.numberOfFrames > 0, "grid");
  VOBJ_FUZZ_CHECK(f.frames.size() == std::size_t(f.numberOfFrames), "one DicomFrame per frame");
  VOBJ_FUZZ_CHECK(f.bitsAllocated == 1 || f.bitsAllocated == 8 || f.bitsAllocated == 16 || f.bitsAllocated == 32,
                  "BitsAllocated");
  VOBJ_FUZZ_CHECK(f.bitsStored >= 1 && f.bitsStored <= f.bitsAllocated, "BitsStored");
  VOBJ_FUZZ_CHECK(f.highBit >= f.bitsStored - 1 && f.highBit < f.bitsAllocated, "HighBit");
  VOBJ_FUZZ_CHECK(f.samplesPerPixel == 1 || f.samplesPerPixel == 3, "SamplesPerPixel");
  VOBJ_FUZZ_CHECK(f.pixelRepresentation == 0 || f.pixelRepresentation == 1, "PixelRepresentation");
  for (const vobj::io::DicomFrame& fr : f.frames) {
    if (fr.position)
      for (int a = 0; a < 3; ++a) VOBJ_FUZZ_CHECK(std::isfinite((*fr.position)[a]), "finite position");
    if (fr.orientation)
      for (double v : *fr.orientation) VOBJ_FUZZ_CHECK(std::isfinite(v), "finite orientation");
    if (fr.pixelSpacing)
      for (double v : *fr.pixelSpacing) VOBJ_FUZZ_CHECK(std::isfinite(v) && v > 0.0, "positive spacing");
    VOBJ_FUZZ_CHECK(std::isfinite(fr.rescaleSlope) && fr.rescaleSlope != 0.0, "rescale slope");
    VOBJ_FUZZ_CHECK(std::isfinite(fr.rescaleIntercept), "rescale intercept");
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto path = vobj::fuzz::writeScratch("header.dcm", data, size);
  try {
    checkFile(vobj::io::readDicomHeader(path));
  } catch (const vobj::Error&) {
  }
  const vobj::io::DicomScan scan = vobj::io::scanDicom({path}, 1);
  for (const auto& f : scan.files) checkFile(f);
  return 0;
}
