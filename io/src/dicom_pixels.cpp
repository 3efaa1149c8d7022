// decodeFrames() and loadPlan(): pixel data through DCMTK codecs, JPEG 2000 through ITK GDCMImageIO.
#include <dcmtk/config/osconfig.h>
#include <dcmtk/dcmdata/dcdeftag.h>
#include <dcmtk/dcmdata/dcfilefo.h>
#include <dcmtk/dcmdata/dcpixel.h>
#include <dcmtk/dcmdata/dcpixseq.h>
#include <dcmtk/dcmdata/dcpxitem.h>
#include <dcmtk/dcmdata/dcrledrg.h>
#include <dcmtk/dcmdata/dcxfer.h>
#include <dcmtk/dcmdata/dcobject.h>
#include <dcmtk/oflog/oflog.h>
#include <dcmtk/dcmjpeg/djdecode.h>
#include <dcmtk/dcmjpls/djdecode.h>

#include <itkGDCMImageIO.h>
#if __has_include(<gdcmTrace.h>)
#include <gdcmTrace.h>
#define VOBJ_HAVE_GDCM_TRACE 1
#endif

#include <algorithm>
#include <cmath>
#include <cstring>
#include <map>
#include <mutex>
#include <type_traits>

#include "dicom_internal.h"
#include "vobj/core/error.h"
#include "vobj/core/parallel.h"
#include "vobj/io/dicom.h"

namespace vobj::io {

namespace detail {
void registerCodecs() {
  static std::once_flag once;
  std::call_once(once, [] {
    // DCMTK logs every stop at Pixel Data and every tolerated oddity; problems reach the user as
    // typed errors and warnings instead.
    OFLog::configure(OFLogger::FATAL_LOG_LEVEL);
    // Elements stored with VR UN (private-tag-safe writers) are read with their dictionary VR.
    dcmEnableUnknownVRConversion.set(OFTrue);
#ifdef VOBJ_HAVE_GDCM_TRACE
    gdcm::Trace::WarningOff();
    gdcm::Trace::DebugOff();
#endif
    DcmRLEDecoderRegistration::registerCodecs();
    DJDecoderRegistration::registerCodecs();
    DJLSDecoderRegistration::registerCodecs();
  });
}
}  // namespace detail

namespace {

const char* kPixelDataTag = "(7FE0,0010) PixelData";

[[noreturn]] void fail(const DicomFile& f, const std::string& msg, const char* tag = kPixelDataTag) {
  throw DicomError(msg, ErrorContext{f.path.string(), tag, ""});
}

bool isJpeg2000(const std::string& uid) {
  return uid == "1.2.840.10008.1.2.4.90" || uid == "1.2.840.10008.1.2.4.91" || uid == "1.2.840.10008.1.2.4.92" ||
         uid == "1.2.840.10008.1.2.4.93";
}

// Stored value of raw bits: shift down to BitsStored, mask, sign-extend.
struct BitUnpack {
  int shift, bits;
  std::uint32_t mask;
  bool isSigned;
  explicit BitUnpack(const DicomFile& f)
      : shift(f.highBit + 1 - f.bitsStored),
        bits(f.bitsStored),
        mask(f.bitsStored >= 32 ? 0xFFFFFFFFu : ((1u << f.bitsStored) - 1u)),
        isSigned(f.pixelRepresentation == 1) {}
  double operator()(std::uint32_t raw) const {
    const std::uint32_t v = (raw >> shift) & mask;
    if (isSigned && (v >> (bits - 1)) & 1u) return double(std::int64_t(v) - (std::int64_t(1) << bits));
    return double(v);
  }
};

std::vector<double> decodeWithItk(const DicomFile& f) {
  try {
    auto io = itk::GDCMImageIO::New();
    io->SetFileName(f.path.string());
    io->ReadImageInformation();
    const unsigned comps = io->GetNumberOfComponents();
    if (comps != 1 && comps != 3) fail(f, "JPEG 2000 image has " + std::to_string(comps) + " components");
    std::size_t pixels = 1;
    for (unsigned d = 0; d < io->GetNumberOfDimensions(); ++d) pixels *= io->GetDimensions(d);
    const std::size_t expected = std::size_t(f.rows) * std::size_t(f.columns) * std::size_t(f.numberOfFrames);
    if (pixels != expected) fail(f, "JPEG 2000 decoder reports " + std::to_string(pixels) + " pixels, header needs " + std::to_string(expected));
    std::vector<char> buf(io->GetImageSizeInBytes());
    io->Read(buf.data());
    std::vector<double> out(pixels);
    using C = itk::IOComponentEnum;
    auto copy = [&](auto tag) {
      using T = decltype(tag);
      const T* p = reinterpret_cast<const T*>(buf.data());
      if (comps == 3)  // GDCM returns RGB: Rec. 601 luminance
        for (std::size_t i = 0; i < pixels; ++i)
          out[i] = 0.299 * double(p[3 * i]) + 0.587 * double(p[3 * i + 1]) + 0.114 * double(p[3 * i + 2]);
      else
        for (std::size_t i = 0; i < pixels; ++i) out[i] = double(p[i]);
    };
    switch (io->GetComponentType()) {
      case C::UCHAR: copy(std::uint8_t{}); break;
      case C::CHAR: copy(std::int8_t{}); break;
      case C::USHORT: copy(std::uint16_t{}); break;
      case C::SHORT: copy(std::int16_t{}); break;
      case C::UINT: copy(std::uint32_t{}); break;
      case C::INT: copy(std::int32_t{}); break;
      case C::FLOAT: copy(float{}); break;
      case C::DOUBLE: copy(double{}); break;
      default: fail(f, "JPEG 2000 decoder returned an unsupported component type");
    }
    // GDCMImageIO applies the modality rescale; undo it to get stored values back.
    const double slope = io->GetRescaleSlope(), intercept = io->GetRescaleIntercept();
    if (slope != 1.0 || intercept != 0.0)
      for (auto& v : out) v = std::round((v - intercept) / slope);
    return out;
  } catch (const itk::ExceptionObject& e) {
    fail(f, std::string("JPEG 2000 decode failed: ") + e.GetDescription());
  }
}

}  // namespace

std::string transferSyntaxName(const std::string& uid) {
  DcmXfer x(uid.c_str());
  if (x.getXfer() == EXS_Unknown) return uid;
  return x.getXferName();
}

std::vector<double> decodeFrames(const DicomFile& f) {
  detail::registerCodecs();
  const std::size_t framePixels = std::size_t(f.rows) * std::size_t(f.columns);
  const std::size_t pixels = framePixels * std::size_t(f.numberOfFrames);
  const std::size_t bytesPer = std::size_t(f.bitsAllocated / 8);
  const std::string tsName = transferSyntaxName(f.transferSyntaxUid) + " (" + f.transferSyntaxUid + ")";

  DcmFileFormat ff;
  const OFCondition st = ff.loadFile(f.path.c_str());
  if (st.bad()) fail(f, std::string("cannot read pixel data: ") + st.text() + " (truncated file or a length past its end)", "");
  DcmDataset* ds = ff.getDataset();
  DcmElement* px = nullptr;
  if (ds->findAndGetElement(DCM_PixelData, px).bad() || !px) fail(f, "missing: no pixel data in the file");

  const DcmXfer xfer(ds->getOriginalXfer());
  if (isJpeg2000(f.transferSyntaxUid)) {
    // DCMTK has no free JPEG 2000 codec; GDCM (inside ITK) decodes it. Check the stream first: a
    // truncated codestream must be a typed error, never a partial image.
    auto* pixData = dynamic_cast<DcmPixelData*>(px);
    DcmPixelSequence* seq = nullptr;
    if (!pixData || pixData->getEncapsulatedRepresentation(ds->getOriginalXfer(), nullptr, seq).bad() || !seq)
      fail(f, "JPEG 2000 pixel data is not encapsulated");
    std::size_t frag = 0;
    for (unsigned long i = 1; i < seq->card(); ++i) {
      DcmPixelItem* item = nullptr;
      if (seq->getItem(item, i).good() && item) frag += item->getLength();
    }
    if (frag == 0) fail(f, "JPEG 2000 pixel data has no fragments");
    return decodeWithItk(f);
  }
  if (xfer.isEncapsulated()) {
    const OFCondition c = ds->chooseRepresentation(EXS_LittleEndianExplicit, nullptr);
    if (c.bad() || !ds->canWriteXfer(EXS_LittleEndianExplicit))
      fail(f, "cannot decode transfer syntax " + tsName + ": " + (c.bad() ? c.text() : "no decoder"));
    if (ds->findAndGetElement(DCM_PixelData, px).bad() || !px) fail(f, "missing after decompression");
  }
  const std::size_t samples = std::size_t(f.samplesPerPixel);
  // After decompression the dataset states the photometric interpretation of what it now holds.
  OFString pi;
  ds->findAndGetOFString(DCM_PhotometricInterpretation, pi);
  const std::string photometric = detail::trim(pi.c_str());
  Uint16 planar = 0;
  ds->findAndGetUint16(DCM_PlanarConfiguration, planar);
  const bool ybr422 = samples == 3 && photometric == "YBR_FULL_422";
  const std::size_t needBytes = ybr422 ? pixels * 2 * bytesPer : pixels * samples * bytesPer;
  const std::size_t have = px->getLength();
  if (have < needBytes)
    fail(f, "has " + std::to_string(have) + " bytes, Rows x Columns x NumberOfFrames x SamplesPerPixel x BitsAllocated/8 needs " +
                std::to_string(needBytes));

  const BitUnpack unpack(f);
  if (samples == 3) {
    // Luminance: Y itself for YBR images, Rec. 601 weights for RGB.
    std::vector<double> raw(have / bytesPer);
    if (f.bitsAllocated == 8) {
      Uint8* p = nullptr;
      if (px->getUint8Array(p).bad() || !p) fail(f, "cannot access 8-bit pixel data");
      for (std::size_t i = 0; i < raw.size(); ++i) raw[i] = unpack(p[i]);
    } else if (f.bitsAllocated == 16) {
      Uint16* p = nullptr;
      if (px->getUint16Array(p).bad() || !p) fail(f, "cannot access 16-bit pixel data");
      for (std::size_t i = 0; i < raw.size(); ++i) raw[i] = unpack(p[i]);
    } else {
      Uint8* p = nullptr;
      if (px->getUint8Array(p).bad() || !p) fail(f, "cannot access 32-bit pixel data");
      for (std::size_t i = 0; i < raw.size(); ++i) {
        std::uint32_t v;
        std::memcpy(&v, p + 4 * i, 4);
        raw[i] = unpack(v);
      }
    }
    std::vector<double> out(pixels);
    const bool isYbr = photometric.rfind("YBR", 0) == 0;
    for (std::size_t fr = 0; fr < std::size_t(f.numberOfFrames); ++fr) {
      const std::size_t base = fr * framePixels;
      for (std::size_t p = 0; p < framePixels; ++p) {
        double a, b, c;
        if (ybr422) {
          const std::size_t q = (base + p) / 2 * 4 + (p % 2);
          out[base + p] = raw[q];
          continue;
        } else if (planar == 1) {
          const std::size_t fb = fr * framePixels * 3;
          a = raw[fb + p];
          b = raw[fb + framePixels + p];
          c = raw[fb + 2 * framePixels + p];
        } else {
          const std::size_t q = (base + p) * 3;
          a = raw[q];
          b = raw[q + 1];
          c = raw[q + 2];
        }
        out[base + p] = isYbr ? a : 0.299 * a + 0.587 * b + 0.114 * c;
      }
    }
    return out;
  }

  std::vector<double> out(pixels);
  if (f.bitsAllocated == 8) {
    Uint8* p = nullptr;
    if (px->getUint8Array(p).bad() || !p) fail(f, "cannot access 8-bit pixel data");
    for (std::size_t i = 0; i < pixels; ++i) out[i] = unpack(p[i]);
  } else if (f.bitsAllocated == 16) {
    Uint16* p = nullptr;
    if (px->getUint16Array(p).bad() || !p) fail(f, "cannot access 16-bit pixel data");
    for (std::size_t i = 0; i < pixels; ++i) out[i] = unpack(p[i]);
  } else {
    if (xfer.getByteOrder() == EBO_BigEndian && px->getVR() == EVR_OW) {
      // DCMTK swapped the big-endian data as 16-bit words: the high word comes first.
      Uint16* w = nullptr;
      if (px->getUint16Array(w).bad() || !w) fail(f, "cannot access 32-bit pixel data");
      for (std::size_t i = 0; i < pixels; ++i) out[i] = unpack((std::uint32_t(w[2 * i]) << 16) | w[2 * i + 1]);
      return out;
    }
    if (xfer.getByteOrder() == EBO_BigEndian) fail(f, "32-bit big-endian pixel data with VR OB is not supported");
    Uint8* p = nullptr;
    if (px->getUint8Array(p).bad() || !p) fail(f, "cannot access 32-bit pixel data");
    for (std::size_t i = 0; i < pixels; ++i) {
      std::uint32_t v;
      std::memcpy(&v, p + 4 * i, 4);
      out[i] = unpack(v);
    }
  }
  return out;
}

Volume loadPlan(const DicomScan& scan, const DicomVolumePlan& plan, int threads) {
  if (plan.slices.empty()) throw DicomError("volume has no slices", ErrorContext{plan.metadata.sourcePath, "", ""});
  const DicomFile& first = scan.files[std::size_t(plan.slices.front().file)];
  const bool resample = !plan.resampleAt.empty();
  bool sameRescale = true;
  for (const auto& s : plan.slices)
    if (s.slope != plan.slices.front().slope || s.intercept != plan.slices.front().intercept) sameRescale = false;
  bool sameFormat = true;
  for (const auto& s : plan.slices) {
    const DicomFile& f = scan.files[std::size_t(s.file)];
    if (f.bitsAllocated != first.bitsAllocated || f.bitsStored != first.bitsStored ||
        f.pixelRepresentation != first.pixelRepresentation)
      sameFormat = false;
  }
  // Stored values keep their type when one rescale serves every slice; otherwise physical floats.
  VoxelType type = VoxelType::Float32;
  if (sameRescale && sameFormat && !resample && first.bitsStored <= 16) {
    if (first.pixelRepresentation == 1) type = VoxelType::Int16;
    else if (first.bitsStored <= 8) type = VoxelType::UInt8;
    else type = VoxelType::UInt16;
  }
  Volume vol(plan.dims, type, plan.worldFromVoxel);
  vol.metadata = plan.metadata;
  if (type != VoxelType::Float32) {
    vol.rescaleSlope = plan.slices.front().slope;
    vol.rescaleIntercept = plan.slices.front().intercept;
  } else if (!sameRescale) {
    vol.metadata.warnings.push_back("RescaleSlope/Intercept vary between slices: stored as float physical values");
  }

  const std::size_t framePixels = std::size_t(plan.dims.x) * std::size_t(plan.dims.y);
  const int nSrc = int(plan.slices.size());
  // Source slices per file, so a multi-frame file is decoded once.
  std::map<int, std::vector<int>> byFile;
  for (int k = 0; k < nSrc; ++k) byFile[plan.slices[std::size_t(k)].file].push_back(k);
  std::vector<std::pair<int, std::vector<int>>> jobs(byFile.begin(), byFile.end());

  std::vector<float> src;  // physical values of the source slices when resampling
  if (resample) src.resize(framePixels * std::size_t(nSrc));
  parallelFor(
      0, std::int64_t(jobs.size()),
      [&](std::int64_t j) {
        const DicomFile& f = scan.files[std::size_t(jobs[std::size_t(j)].first)];
        if (f.rows != plan.dims.y || f.columns != plan.dims.x)
          fail(f, "Rows/Columns differ from the rest of the volume", "(0028,0010) Rows");
        const std::vector<double> values = decodeFrames(f);
        for (int k : jobs[std::size_t(j)].second) {
          const DicomSliceRef& s = plan.slices[std::size_t(k)];
          const double* in = values.data() + framePixels * std::size_t(s.frame);
          if (resample) {
            float* o = src.data() + framePixels * std::size_t(k);
            for (std::size_t p = 0; p < framePixels; ++p) o[p] = float(in[p] * s.slope + s.intercept);
          } else if (type == VoxelType::Float32) {
            float* o = vol.voxels<float>().data() + framePixels * std::size_t(k);
            for (std::size_t p = 0; p < framePixels; ++p) o[p] = float(in[p] * s.slope + s.intercept);
          } else {
            // Stored values already fit the type chosen from BitsStored/PixelRepresentation.
            const std::size_t base = framePixels * std::size_t(k);
            auto put = [&](auto* o) {
              using T = std::remove_pointer_t<decltype(o)>;
              for (std::size_t p = 0; p < framePixels; ++p) o[base + p] = T(in[p]);
            };
            if (type == VoxelType::Int16) put(vol.voxels<std::int16_t>().data());
            else if (type == VoxelType::UInt16) put(vol.voxels<std::uint16_t>().data());
            else put(vol.voxels<std::uint8_t>().data());
          }
        }
      },
      threads);
  if (resample) {
    float* o = vol.voxels<float>().data();
    parallelFor(
        0, std::int64_t(plan.resampleAt.size()),
        [&](std::int64_t k) {
          const double at = plan.resampleAt[std::size_t(k)];
          const int j0 = std::clamp(int(std::floor(at)), 0, nSrc - 1);
          const int j1 = std::min(j0 + 1, nSrc - 1);
          const float t = float(at - j0);
          const float* a = src.data() + framePixels * std::size_t(j0);
          const float* b = src.data() + framePixels * std::size_t(j1);
          float* dst = o + framePixels * std::size_t(k);
          for (std::size_t p = 0; p < framePixels; ++p) dst[p] = a[p] + t * (b[p] - a[p]);
        },
        threads);
  }
  return vol;
}

}  // namespace vobj::io
