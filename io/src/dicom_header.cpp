// readDicomHeader(): one file's header through DCMTK, parsing stopped before Pixel Data.
#include <dcmtk/config/osconfig.h>
#include <dcmtk/dcmdata/dcdeftag.h>
#include <dcmtk/dcmdata/dcfilefo.h>
#include <dcmtk/dcmdata/dcitem.h>
#include <dcmtk/dcmdata/dcmetinf.h>
#include <dcmtk/dcmdata/dcsequen.h>
#include <dcmtk/dcmdata/dcuid.h>

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <sstream>
#include <cstdio>
#include <fstream>

#include "dicom_internal.h"
#include "vobj/core/error.h"
#include "vobj/io/dicom.h"
#include "vobj/io/suv.h"

namespace vobj::io {

namespace detail {

std::string trim(const char* s) {
  std::string v = s ? s : "";
  const auto b = v.find_first_not_of(" \t\r\n");
  if (b == std::string::npos) return "";
  const auto e = v.find_last_not_of(" \t\r\n");
  return v.substr(b, e - b + 1);
}

std::string tagName(std::uint16_t group, std::uint16_t element, const char* keyword) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "(%04X,%04X) ", group, element);
  return buf + std::string(keyword);
}

std::string tagOf(const DcmTagKey& key) {
  DcmTag tag(key);
  return tagName(key.getGroup(), key.getElement(), tag.getTagName());
}

[[noreturn]] void fail(const std::filesystem::path& file, const DcmTagKey& key, const std::string& message) {
  throw DicomError(message, ErrorContext{file.string(), tagOf(key), ""});
}

std::string str(DcmItem& item, const DcmTagKey& key) {
  OFString v;
  if (item.findAndGetOFStringArray(key, v).good()) return trim(v.c_str());
  return "";
}

DcmItem* functionalGroup(DcmItem* perFrame, DcmItem* shared, const DcmTagKey& sequence) {
  DcmItem* item = nullptr;
  if (perFrame && perFrame->findAndGetSequenceItem(sequence, item, 0).good() && item) return item;
  if (shared && shared->findAndGetSequenceItem(sequence, item, 0).good() && item) return item;
  return nullptr;
}

bool looksLikeDicom(const std::filesystem::path& path, std::uintmax_t size) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return false;
  unsigned char b[132] = {};
  in.read(reinterpret_cast<char*>(b), sizeof b);
  const auto got = in.gcount();
  if (got >= 132 && b[128] == 'D' && b[129] == 'I' && b[130] == 'C' && b[131] == 'M') return true;
  // A bare dataset (no Part 10 preamble) starts with a group 0002 or 0008 element, little endian.
  if (size >= 8 && got >= 8 && (b[0] == 0x08 || b[0] == 0x02) && b[1] == 0x00 && b[3] == 0x00) return true;
  // ... or big endian.
  if (size >= 8 && got >= 8 && b[0] == 0x00 && (b[1] == 0x08 || b[1] == 0x02) && b[2] == 0x00) return true;
  return false;
}

}  // namespace detail

namespace {

using detail::fail;
using detail::functionalGroup;
using detail::str;
using detail::tagOf;
using detail::trim;
// A DS or IS value that is present but not a number (an empty component, "1A", an overflow):
// readDicomHeader() turns it into a DicomError naming the file and the tag. DCMTK's own
// conversion reads such strings as 0, a prefix or infinity, which would be a silent misreading.
struct MalformedValue {
  DcmTagKey key;
  std::string text;
};

// Component `pos` of a decimal or integer string, parsed whole.
std::optional<double> numberString(DcmElement& e, const DcmTagKey& key, unsigned long pos, bool integral) {
  if (e.getLength() == 0 || e.getVM() == 0) return std::nullopt;  // an empty value: absent
  OFString raw;
  if (e.getOFString(raw, pos).bad()) return std::nullopt;
  const std::string t = trim(raw.c_str());
  if (t.empty()) {
    if (e.getVM() == 1) return std::nullopt;  // only spaces: absent too
    throw MalformedValue{key, "component " + std::to_string(pos + 1) + " of " + std::to_string(e.getVM()) + " is empty"};
  }
  char* end = nullptr;
  errno = 0;
  const double v = std::strtod(t.c_str(), &end);
  const bool whole = end == t.c_str() + t.size();
  if (!whole || errno == ERANGE || !std::isfinite(v) || (integral && v != std::floor(v)))
    throw MalformedValue{key, "'" + t + "' is not " + (integral ? "an integer" : "a finite number")};
  return v;
}

std::optional<double> num(DcmItem& item, const DcmTagKey& key, unsigned long pos = 0) {
  DcmElement* e = nullptr;
  if (item.findAndGetElement(key, e).bad() || !e) return std::nullopt;
  if (e->getVR() == EVR_DS || e->getVR() == EVR_IS) return numberString(*e, key, pos, e->getVR() == EVR_IS);
  Float64 v = 0;
  if (item.findAndGetFloat64(key, v, pos).good()) return double(v);
  return std::nullopt;
}
std::optional<int> integer(DcmItem& item, const DcmTagKey& key) {
  DcmElement* e = nullptr;
  if (item.findAndGetElement(key, e).good() && e && (e->getVR() == EVR_IS || e->getVR() == EVR_DS)) {
    const std::optional<double> d = numberString(*e, key, 0, true);
    if (d && std::abs(*d) > 2147483647.0) throw MalformedValue{key, "is out of range"};
    return d ? std::optional<int>(int(*d)) : std::nullopt;
  }
  Sint32 v = 0;
  if (item.findAndGetSint32(key, v).good()) return int(v);
  Uint16 u = 0;
  if (item.findAndGetUint16(key, u).good()) return int(u);
  Sint16 ss = 0;
  if (item.findAndGetSint16(key, ss).good()) return int(ss);
  if (auto d = num(item, key); d && std::isfinite(*d)) return int(*d);
  return std::nullopt;
}
int count(DcmItem& item, const DcmTagKey& key) {
  DcmElement* e = nullptr;
  if (item.findAndGetElement(key, e).bad() || !e) return 0;
  return int(e->getVM());
}
// For values the image does not depend on (SUV inputs, echo time, series and instance numbers):
// read(item, key), where a malformed value is left out with a warning instead of making the whole
// file unreadable.
template <class Read>
auto orWarn(Read read, DcmItem& item, const DcmTagKey& key, std::vector<std::string>& warnings) {
  try {
    return read(item, key);
  } catch (const MalformedValue& m) {
    warnings.push_back(tagOf(key) + " " + m.text + ": ignored");
    return decltype(read(item, key))();
  }
}
std::optional<double> optionalNum(DcmItem& item, const DcmTagKey& key, std::vector<std::string>& warnings) {
  return orWarn([](DcmItem& i, const DcmTagKey& k) { return num(i, k); }, item, key, warnings);
}
std::optional<int> optionalInteger(DcmItem& item, const DcmTagKey& key, std::vector<std::string>& warnings) {
  return orWarn(integer, item, key, warnings);
}

// First item of sequence `seq` in `item`, or nullptr.
DcmItem* firstItem(DcmItem* item, const DcmTagKey& seq) {
  if (!item) return nullptr;
  DcmItem* out = nullptr;
  if (item->findAndGetSequenceItem(seq, out, 0).good()) return out;
  return nullptr;
}

// Reads position / orientation / spacing / rescale / timing of one frame from `src` items.
void readGeometry(DcmItem& item, DicomFrame& f, const std::filesystem::path& path) {
  if (count(item, DCM_ImagePositionPatient) >= 3) {
    dvec3 p;
    for (int a = 0; a < 3; ++a) p[a] = *num(item, DCM_ImagePositionPatient, a);
    f.position = p;
  } else if (count(item, DCM_ImagePositionPatient) > 0) {
    fail(path, DCM_ImagePositionPatient, "needs 3 values");
  }
  if (count(item, DCM_ImageOrientationPatient) >= 6) {
    std::array<double, 6> o;
    for (int a = 0; a < 6; ++a) o[a] = *num(item, DCM_ImageOrientationPatient, a);
    f.orientation = o;
  } else if (count(item, DCM_ImageOrientationPatient) > 0) {
    fail(path, DCM_ImageOrientationPatient, "needs 6 values");
  }
  if (count(item, DCM_PixelSpacing) >= 2) f.pixelSpacing = std::array<double, 2>{*num(item, DCM_PixelSpacing, 0), *num(item, DCM_PixelSpacing, 1)};
  if (auto t = num(item, DCM_SliceThickness)) f.sliceThickness = *t;
}

void readRescale(DcmItem& item, DicomFrame& f) {
  if (auto s = num(item, DCM_RescaleSlope)) f.rescaleSlope = *s;
  if (auto i = num(item, DCM_RescaleIntercept)) f.rescaleIntercept = *i;
}

void validateFrame(const DicomFrame& f, const std::filesystem::path& path) {
  if (f.position)
    for (int a = 0; a < 3; ++a)
      if (!std::isfinite((*f.position)[a])) fail(path, DCM_ImagePositionPatient, "value is not a finite number");
  if (f.orientation) {
    for (double v : *f.orientation)
      if (!std::isfinite(v)) fail(path, DCM_ImageOrientationPatient, "value is not a finite number");
    const dvec3 r((*f.orientation)[0], (*f.orientation)[1], (*f.orientation)[2]);
    const dvec3 c((*f.orientation)[3], (*f.orientation)[4], (*f.orientation)[5]);
    // 1e-3: scanners write 6 decimals or fewer; anything further off is not a rotation.
    if (std::abs(glm::length(r) - 1.0) > 1e-3 || std::abs(glm::length(c) - 1.0) > 1e-3 || std::abs(glm::dot(r, c)) > 1e-3)
      fail(path, DCM_ImageOrientationPatient, "row and column directions are not orthonormal");
  }
  // 1e5 mm (100 m) and 1e7 mm: far beyond any scanner, short of where the voxel-to-patient
  // matrix stops being invertible in double.
  if (f.pixelSpacing)
    for (double v : *f.pixelSpacing)
      if (!std::isfinite(v) || !(v > 0.0) || v > 1e5)
        fail(path, DCM_PixelSpacing, "value " + (std::ostringstream() << v).str() + " is not a positive spacing up to 100 m");
  if (f.position)
    for (int a = 0; a < 3; ++a)
      if (std::abs((*f.position)[a]) > 1e7) fail(path, DCM_ImagePositionPatient, "value is more than 10 km from the origin");
  if (f.sliceThickness && (!std::isfinite(*f.sliceThickness) || *f.sliceThickness > 1e5))
    fail(path, DCM_SliceThickness, "value is not a finite thickness up to 100 m");
  if (!std::isfinite(f.rescaleSlope) || f.rescaleSlope == 0.0) fail(path, DCM_RescaleSlope, "is zero or not finite");
  if (!std::isfinite(f.rescaleIntercept)) fail(path, DCM_RescaleIntercept, "is not finite");
}

}  // namespace

namespace {
DicomFile readHeader(const std::filesystem::path& path);

// Keys that tell volumes at one slice position apart (groupDicom()), from a classic header.
void readVolumeKeys(DcmItem& ds, DicomFrame& f, DicomFile& file) {
  f.contentTimeS = parseDicomTime(str(ds, DCM_ContentTime));
  f.echoNumber = optionalInteger(ds, DCM_EchoNumbers, file.warnings);
  f.echoTimeMs = file.echoTime;
  f.frameType = file.imageType;
  f.bValue = optionalNum(ds, DCM_DiffusionBValue, file.warnings);
  if (count(ds, DCM_DiffusionGradientOrientation) == 3)
    f.gradient = dvec3(*num(ds, DCM_DiffusionGradientOrientation, 0), *num(ds, DCM_DiffusionGradientOrientation, 1),
                       *num(ds, DCM_DiffusionGradientOrientation, 2));
  detail::readPrivateDiffusion(ds, f);
}

// DimensionIndexPointer of each index of DimensionIndexValues; the meaning of the first index
// that is not spatial (in-stack position, image position, stack) goes to file.dimensionMeaning.
std::vector<DcmTagKey> dimensionPointers(DcmItem& ds, DicomFile& file) {
  std::vector<DcmTagKey> out;
  DcmSequenceOfItems* seq = nullptr;
  if (ds.findAndGetSequence(DCM_DimensionIndexSequence, seq).bad() || !seq) return out;
  for (unsigned long i = 0; i < seq->card(); ++i) {
    const Uint16* at = nullptr;
    unsigned long n = 0;
    DcmTagKey key;
    if (seq->getItem(i)->findAndGetUint16Array(DCM_DimensionIndexPointer, at, &n).good() && at && n >= 2)
      key = DcmTagKey(at[0], at[1]);
    out.push_back(key);
    if (!file.dimensionMeaning.empty() || key == DCM_InStackPositionNumber || key == DCM_ImagePositionPatient ||
        key == DCM_StackID)
      continue;
    if (key == DCM_TemporalPositionIndex || key == DCM_TemporalPositionTimeOffset || key == DCM_FrameAcquisitionDateTime)
      file.dimensionMeaning = "time";
    else if (key == DCM_NominalCardiacTriggerDelayTime || key == DCM_NominalPercentageOfCardiacPhase)
      file.dimensionMeaning = "phase";
    else if (key == DCM_EffectiveEchoTime || key == DCM_EchoNumbers)
      file.dimensionMeaning = "echo";
    else if (key == DCM_DiffusionBValue || key == DCM_DiffusionGradientOrientation)
      file.dimensionMeaning = "b-value";
    else
      file.dimensionMeaning = "index";
  }
  return out;
}

// The same keys of one enhanced frame, from its functional groups.
void readFrameVolumeKeys(DcmItem* pf, DcmItem* shared, const std::vector<DcmTagKey>& dimensions, DicomFrame& f,
                         DicomFile& file) {
  if (DcmItem* g = functionalGroup(pf, shared, DCM_FrameContentSequence)) {
    f.dimensionIndex.clear();
    for (std::size_t k = 0; k < dimensions.size(); ++k) {
      const DcmTagKey& key = dimensions[k];
      if (key == DCM_InStackPositionNumber || key == DCM_ImagePositionPatient || key == DCM_StackID) continue;
      Uint32 v = 0;
      if (g->findAndGetUint32(DCM_DimensionIndexValues, v, unsigned(k)).good()) f.dimensionIndex.push_back(int(v));
    }
  }
  for (const DcmTagKey& seq : {DCM_MRImageFrameTypeSequence, DCM_CTImageFrameTypeSequence})
    if (DcmItem* g = functionalGroup(pf, shared, seq)) f.frameType = str(*g, DCM_FrameType);
  if (DcmItem* g = functionalGroup(pf, shared, DCM_MREchoSequence))
    if (auto t = optionalNum(*g, DCM_EffectiveEchoTime, file.warnings)) f.echoTimeMs = *t;
  if (DcmItem* g = functionalGroup(pf, shared, DCM_MRDiffusionSequence)) {
    if (auto b = optionalNum(*g, DCM_DiffusionBValue, file.warnings)) f.bValue = *b;
    if (DcmItem* d = firstItem(g, DCM_DiffusionGradientDirectionSequence); d && count(*d, DCM_DiffusionGradientOrientation) == 3)
      f.gradient = dvec3(*num(*d, DCM_DiffusionGradientOrientation, 0), *num(*d, DCM_DiffusionGradientOrientation, 1),
                         *num(*d, DCM_DiffusionGradientOrientation, 2));
  }
}
}  // namespace

DicomFile readDicomHeader(const std::filesystem::path& path) {
  try {
    return readHeader(path);
  } catch (const MalformedValue& m) {
    fail(path, m.key, m.text);
  } catch (const std::bad_alloc&) {
    throw DicomError("not enough memory to read the header", ErrorContext{path.string()});
  } catch (const Error&) {
    throw;
  } catch (const std::exception& e) {
    // DCMTK throws standard exceptions too: a std::out_of_range for a directory record whose
    // record type is a string sized by a corrupt length (tests/fuzz/regressions/dicom_header).
    throw DicomError(std::string("DCMTK failed while parsing the header: ") + e.what(), ErrorContext{path.string()});
  }
}

namespace {
// Identity, description and acquisition keys of the file and its series.
void readIdentity(DcmDataset& ds, DcmMetaInfo& meta, const std::filesystem::path& path, DicomFile& out) {
  out.transferSyntaxUid = str(meta, DCM_TransferSyntaxUID);
  if (out.transferSyntaxUid.empty()) {
    DcmXfer x(ds.getOriginalXfer());
    out.transferSyntaxUid = x.getXferID();
  }
  out.sopClassUid = str(ds, DCM_SOPClassUID);
  if (out.sopClassUid.empty()) out.sopClassUid = str(meta, DCM_MediaStorageSOPClassUID);
  if (out.sopClassUid == UID_MediaStorageDirectoryStorage)
    throw DicomError("is a DICOMDIR", ErrorContext{path.string(), "(0002,0002) MediaStorageSOPClassUID", ""});
  // Its frames are segments, not slices: read as one they would stack organs as if they were
  // positions or time points. io::load(file) and io::loadLabels() read it onto its image's grid.
  if (out.sopClassUid == UID_SegmentationStorage)
    throw DicomError(
        "is a DICOM Segmentation (SEG): labels of another series, read with the image it segments "
        "(a scene source's label_path, vobj scene ghost --labels, or the SEG file itself)",
        ErrorContext{path.string(), "(0008,0016) SOPClassUID", ""});
  out.sopInstanceUid = str(ds, DCM_SOPInstanceUID);
  out.studyUid = str(ds, DCM_StudyInstanceUID);
  out.seriesUid = str(ds, DCM_SeriesInstanceUID);
  out.frameOfReferenceUid = str(ds, DCM_FrameOfReferenceUID);
  out.modality = str(ds, DCM_Modality);
  out.seriesDescription = str(ds, DCM_SeriesDescription);
  out.studyDescription = str(ds, DCM_StudyDescription);
  out.patientName = str(ds, DCM_PatientName);
  out.photometric = str(ds, DCM_PhotometricInterpretation);
  out.rescaleType = str(ds, DCM_RescaleType);
  out.imageType = str(ds, DCM_ImageType);
  out.seriesNumber = optionalInteger(ds, DCM_SeriesNumber, out.warnings).value_or(0);
  out.echoTime = optionalNum(ds, DCM_EchoTime, out.warnings);
  out.repetitionTimeMs = optionalNum(ds, DCM_RepetitionTime, out.warnings);
  out.spacingBetweenSlices = optionalNum(ds, DCM_SpacingBetweenSlices, out.warnings);
  out.numberOfTemporalPositions = optionalInteger(ds, DCM_NumberOfTemporalPositions, out.warnings);
  out.manufacturer = str(ds, DCM_Manufacturer);
  out.cardiacNumberOfImages = integer(ds, DCM_CardiacNumberOfImages);
}

// The image pixel module: sizes, bit depths, photometric interpretation, and what a decode may
// allocate (checked against the bytes the file holds).
void readPixelModule(DcmDataset& ds, const std::filesystem::path& path, DicomFile& out) {
  const auto rows = integer(ds, DCM_Rows), cols = integer(ds, DCM_Columns);
  if (!rows || !cols) fail(path, DCM_Rows, "no Rows/Columns: not an image (SOP class " + out.sopClassUid + ")");
  out.rows = *rows;
  out.columns = *cols;
  if (out.rows <= 0 || out.columns <= 0) fail(path, DCM_Rows, "Rows and Columns must be positive");
  out.numberOfFrames = integer(ds, DCM_NumberOfFrames).value_or(1);
  if (out.numberOfFrames <= 0) fail(path, DCM_NumberOfFrames, "must be positive");
  // Each frame costs a DicomFrame before any pixel is read; the longest real multi-frame files
  // (cine, 3D ultrasound) have some 10^4 frames.
  constexpr int kMaxFrames = 1 << 20;
  if (out.numberOfFrames > kMaxFrames)
    fail(path, DCM_NumberOfFrames, std::to_string(out.numberOfFrames) + " frames: more than the " +
                                       std::to_string(kMaxFrames) + " VObjects reads");
  out.samplesPerPixel = integer(ds, DCM_SamplesPerPixel).value_or(1);
  out.bitsAllocated = integer(ds, DCM_BitsAllocated).value_or(0);
  out.bitsStored = integer(ds, DCM_BitsStored).value_or(out.bitsAllocated);
  out.highBit = integer(ds, DCM_HighBit).value_or(out.bitsStored - 1);
  out.pixelRepresentation = integer(ds, DCM_PixelRepresentation).value_or(0);
  // 1: packed bits (segmentations, PS3.5 8.1.1), decoded to 0/1 in UInt8 voxels.
  if (out.bitsAllocated != 1 && out.bitsAllocated != 8 && out.bitsAllocated != 16 && out.bitsAllocated != 32)
    fail(path, DCM_BitsAllocated, "must be 1, 8, 16 or 32, is " + std::to_string(out.bitsAllocated));
  if (out.bitsStored < 1 || out.bitsStored > out.bitsAllocated)
    fail(path, DCM_BitsStored, "must be in [1, BitsAllocated], is " + std::to_string(out.bitsStored));
  if (out.highBit < out.bitsStored - 1 || out.highBit >= out.bitsAllocated)
    fail(path, DCM_HighBit, "outside BitsAllocated " + std::to_string(out.bitsAllocated) + " or below BitsStored-1 (is " +
                                std::to_string(out.highBit) + ")");
  if (out.pixelRepresentation != 0 && out.pixelRepresentation != 1)
    fail(path, DCM_PixelRepresentation, "must be 0 or 1");
  if (out.samplesPerPixel != 1 && out.samplesPerPixel != 3)
    fail(path, DCM_SamplesPerPixel, "must be 1 or 3, is " + std::to_string(out.samplesPerPixel));
  // PS3.3 C.7.6.3.1.2: MONOCHROME1/2 have one sample per pixel, RGB and the YBR family three (a
  // decoder that believes the other would read, or write, the wrong number of bytes).
  const bool monochrome = out.photometric == "MONOCHROME1" || out.photometric == "MONOCHROME2";
  const bool colour = out.photometric == "RGB" || out.photometric.rfind("YBR", 0) == 0;
  if ((monochrome && out.samplesPerPixel != 1) || (colour && out.samplesPerPixel != 3))
    fail(path, DCM_PhotometricInterpretation,
         out.photometric + " does not go with SamplesPerPixel " + std::to_string(out.samplesPerPixel));
  if (out.samplesPerPixel == 3)
    out.warnings.push_back("colour image (" + out.photometric + ") converted to luminance (Rec. 601 weights)");
  if (out.photometric == "PALETTE COLOR") fail(path, DCM_PhotometricInterpretation, "palette colour images are not scalar volumes");

  // Cap what a decode may allocate by the bytes actually present: uncompressed data must fit in the
  // file; compressed data is bounded by a generous ratio (run-length and JPEG-LS on flat images).
  const int samplesStored = out.photometric == "YBR_FULL_422" ? 2 : out.samplesPerPixel;  // 4:2:2 shares chroma
  const double needed = double(out.rows) * out.columns * out.numberOfFrames * samplesStored * (out.bitsAllocated / 8.0);
  const DcmXfer xfer(out.transferSyntaxUid.c_str());
  const bool encapsulated = xfer.isEncapsulated() || xfer.getStreamCompression() != ESC_none;
  const double cap = encapsulated ? std::max(double(out.fileSize) * 4096.0, 64.0 * 1024 * 1024) : double(out.fileSize);
  if (needed > cap || needed > double(Volume::maxVoxels) * 4)
    fail(path, DCM_PixelData,
         "Rows x Columns x NumberOfFrames needs " + std::to_string(std::uint64_t(needed)) + " bytes but the file has " +
             std::to_string(out.fileSize));
  // Every encapsulated frame takes at least one fragment, 8 bytes of item header (PS3.5 A.4): a
  // NumberOfFrames beyond that is not in the file, and sizes the per-frame tables below.
  if (xfer.isEncapsulated() && double(out.numberOfFrames) * 8.0 > double(out.fileSize))
    fail(path, DCM_NumberOfFrames,
         std::to_string(out.numberOfFrames) + " frames cannot fit in a file of " + std::to_string(out.fileSize) +
             " bytes (each compressed frame needs an 8-byte fragment header at least)");

  // Padding voxels (outside the reconstructed field of view) keep their value, as every other
  // converter does; the warning says which value is padding so nobody reads it as tissue. With
  // implicit VR the dictionary's US-or-SS is read as US: signed images reinterpret it.
  if (auto pad = integer(ds, DCM_PixelPaddingValue)) {
    long v = *pad;
    if (out.pixelRepresentation == 1 && v > 32767) v -= 65536;
    out.pixelPaddingValue = double(v);
  }
}

// What the SUV factors need (docs/dicom.md).
void readPet(DcmDataset& ds, DicomFile& out) {
  out.pet.units = str(ds, DCM_Units);
  out.pet.decayCorrection = str(ds, DCM_DecayCorrection);
  out.pet.correctedImage = str(ds, DCM_CorrectedImage);
  out.pet.seriesDate = str(ds, DCM_SeriesDate);
  out.pet.seriesTime = str(ds, DCM_SeriesTime);
  out.pet.acquisitionDate = str(ds, DCM_AcquisitionDate);
  out.pet.acquisitionTime = str(ds, DCM_AcquisitionTime);
  out.pet.patientWeightKg = optionalNum(ds, DCM_PatientWeight, out.warnings);
  if (DcmItem* rp = firstItem(&ds, DCM_RadiopharmaceuticalInformationSequence)) {
    out.pet.injectionTime = str(*rp, DCM_RadiopharmaceuticalStartTime);
    out.pet.injectionDateTime = str(*rp, DCM_RadiopharmaceuticalStartDateTime);
    out.pet.totalDoseBq = optionalNum(*rp, DCM_RadionuclideTotalDose, out.warnings);
    out.pet.halfLifeS = optionalNum(*rp, DCM_RadionuclideHalfLife, out.warnings);
  }
}

// Enhanced images: each frame from its per-frame functional groups, defaulting to the shared ones.
void readEnhancedFrames(DcmSequenceOfItems* perFrameSeq, DcmItem* shared, const DicomFrame& base,
                        const std::vector<DcmTagKey>& dimensions, const std::filesystem::path& path,
                        DicomFile& out) {
  const int n = out.numberOfFrames;
  if (perFrameSeq && int(perFrameSeq->card()) < n)
    fail(path, DCM_PerFrameFunctionalGroupsSequence,
         "has " + std::to_string(perFrameSeq->card()) + " items for " + std::to_string(n) + " frames");
  out.frames.reserve(std::size_t(n));
  for (int i = 0; i < n; ++i) {
    DcmItem* pf = perFrameSeq ? perFrameSeq->getItem(unsigned(i)) : nullptr;
    DicomFrame f = base;
    f.index = i;
    if (DcmItem* g = functionalGroup(pf, shared, DCM_PlanePositionSequence)) readGeometry(*g, f, path);
    if (DcmItem* g = functionalGroup(pf, shared, DCM_PlaneOrientationSequence)) readGeometry(*g, f, path);
    if (DcmItem* g = functionalGroup(pf, shared, DCM_PixelMeasuresSequence)) readGeometry(*g, f, path);
    if (DcmItem* g = functionalGroup(pf, shared, DCM_PixelValueTransformationSequence)) {
      readRescale(*g, f);
      if (out.rescaleType.empty()) out.rescaleType = str(*g, DCM_RescaleType);
    }
    readFrameVolumeKeys(pf, shared, dimensions, f, out);
    if (DcmItem* g = functionalGroup(pf, shared, DCM_FrameContentSequence)) {
      if (auto t = integer(*g, DCM_TemporalPositionIndex)) f.temporalPosition = *t;
      if (auto dt = parseDicomDateTime(str(*g, DCM_FrameAcquisitionDateTime))) f.acquisitionTimeS = std::fmod(*dt, 86400.0);
    }
    if (DcmItem* g = functionalGroup(pf, shared, DCM_CardiacSynchronizationSequence)) {
      if (auto t = num(*g, DCM_NominalCardiacTriggerDelayTime)) f.triggerTimeMs = *t;
      if (auto p = num(*g, DCM_NominalPercentageOfCardiacPhase)) f.cardiacPhasePercent = *p;
    }
    if (DcmItem* g = functionalGroup(pf, shared, DCM_TemporalPositionSequence))
      if (auto t = num(*g, DCM_TemporalPositionTimeOffset)) f.triggerTimeMs = *t * 1000.0;
    validateFrame(f, path);
    out.frames.push_back(f);
  }
}

// Classic images: one frame described at the top level, or classic multi-frame.
void readClassicFrames(DcmDataset& ds, DicomFrame base, const std::filesystem::path& path, DicomFile& out) {
  validateFrame(base, path);
  // Classic multi-frame without functional groups: frames are stacked along the normal at
  // GridFrameOffsetVector, else SpacingBetweenSlices, else SliceThickness, else 1 mm.
  const int n = out.numberOfFrames;
  std::vector<double> offsets;
  if (n > 1 && (!base.orientation || !base.position)) {
    // Multi-frame without geometry (stripped or non-patient images): an identity frame is
    // assumed so the frames still form a volume; the warning says so.
    if (!base.orientation) out.warnings.push_back("no (0020,0037) ImageOrientationPatient: identity orientation assumed");
    if (!base.position) out.warnings.push_back("no (0020,0032) ImagePositionPatient: origin at 0 assumed");
    if (!base.orientation) base.orientation = std::array<double, 6>{1, 0, 0, 0, 1, 0};
    if (!base.position) base.position = dvec3(0.0);
  }
  if (n > 1) {
    if (count(ds, DCM_GridFrameOffsetVector) >= n) {
      // PS3.3 C.8.8.3.2: offsets are relative to ImagePositionPatient when the first is 0, and
      // z coordinates (the first equal to ImagePositionPatient's) otherwise; measured from the
      // first offset, both read the same.
      const double first = num(ds, DCM_GridFrameOffsetVector, 0).value_or(0.0);
      for (int i = 0; i < n; ++i) offsets.push_back(num(ds, DCM_GridFrameOffsetVector, unsigned(i)).value_or(i) - first);
      for (double o : offsets)
        if (!std::isfinite(o) || std::abs(o) > 1e7)  // the 10 km of validateFrame()
          fail(path, DCM_GridFrameOffsetVector, "value is not finite or more than 10 km from the first frame");
    } else {
      double step = num(ds, DCM_SpacingBetweenSlices).value_or(base.sliceThickness.value_or(1.0));
      if (!std::isfinite(step) || step == 0.0) step = 1.0;
      if (std::abs(step) > 1e5)
        fail(path, DCM_SpacingBetweenSlices, "value is not a spacing up to 100 m");
      for (int i = 0; i < n; ++i) offsets.push_back(i * step);
    }
    out.warnings.push_back("multi-frame image without per-frame positions: frames stacked along the normal");
  }
  for (int i = 0; i < n; ++i) {
    DicomFrame f = base;
    f.index = i;
    if (n > 1 && f.position && f.orientation) {
      const auto& o = *f.orientation;
      const dvec3 normal = glm::cross(dvec3(o[0], o[1], o[2]), dvec3(o[3], o[4], o[5]));
      f.position = *f.position + normal * offsets[std::size_t(i)];
    }
    out.frames.push_back(f);
  }
  if (out.imageType.find("MOSAIC") != std::string::npos) detail::applyMosaic(ds, out);
}

DicomFile readHeader(const std::filesystem::path& path) {
  detail::registerCodecs();
  std::error_code ec;
  DicomFile out;
  out.path = path;
  out.fileSize = std::filesystem::file_size(path, ec);
  if (ec) throw IoError("cannot read: " + ec.message(), ErrorContext{path.string(), "", ""});
  if (!detail::looksLikeDicom(path, out.fileSize)) throw IoError("not a DICOM file", ErrorContext{path.string(), "", ""});

  DcmFileFormat ff;
  // Values above 4 KiB (private blobs, icons) stay on disk; parsing stops at Pixel Data.
  const OFCondition st = ff.loadFileUntilTag(path.c_str(), EXS_Unknown, EGL_noChange, 4096, ERM_autoDetect, DCM_PixelData);
  if (st.bad()) throw DicomError(std::string("unreadable header: ") + st.text(), ErrorContext{path.string(), "", ""});
  DcmDataset& ds = *ff.getDataset();
  DcmMetaInfo& meta = *ff.getMetaInfo();

  readIdentity(ds, meta, path, out);
  readPixelModule(ds, path, out);
  readPet(ds, out);

  // Frames: classic images have one frame described at the top level; enhanced images describe
  // each frame in the per-frame functional groups, defaulting to the shared ones.
  DicomFrame base;
  readGeometry(ds, base, path);
  readRescale(ds, base);
  base.triggerTimeMs = num(ds, DCM_TriggerTime);
  base.temporalPosition = integer(ds, DCM_TemporalPositionIdentifier);
  base.cardiacPhasePercent = num(ds, DCM_NominalPercentageOfCardiacPhase);
  base.acquisitionTimeS = parseDicomTime(out.pet.acquisitionTime);
  base.instanceNumber = optionalInteger(ds, DCM_InstanceNumber, out.warnings);
  readVolumeKeys(ds, base, out);
  const std::vector<DcmTagKey> dimensions = dimensionPointers(ds, out);

  DcmSequenceOfItems* perFrameSeq = nullptr;
  DcmItem* shared = firstItem(&ds, DCM_SharedFunctionalGroupsSequence);
  ds.findAndGetSequence(DCM_PerFrameFunctionalGroupsSequence, perFrameSeq);
  out.enhanced = perFrameSeq || shared;
  if (out.enhanced)
    readEnhancedFrames(perFrameSeq, shared, base, dimensions, path, out);
  else
    readClassicFrames(ds, base, path, out);
  return out;
}
}  // namespace

}  // namespace vobj::io
