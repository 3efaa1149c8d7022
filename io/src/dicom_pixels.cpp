// decodeFrames() and loadPlan(): pixel data through DCMTK codecs; JPEG 2000 codestreams, which DCMTK
// extracts from the file, through OpenJPEG (jpeg2000.h).
#include <dcmtk/config/osconfig.h>
#include <dcmtk/dcmdata/dcdeftag.h>
#include <dcmtk/dcmdata/dcfilefo.h>
#include <dcmtk/dcmdata/dcpixel.h>
#include <dcmtk/dcmdata/dcpixseq.h>
#include <dcmtk/dcmdata/dcpxitem.h>
#include <dcmtk/dcmdata/dcrledec.h>
#include <dcmtk/dcmdata/dcrledrg.h>
#include <dcmtk/dcmdata/dcxfer.h>
#include <dcmtk/dcmdata/dcobject.h>
#include <dcmtk/oflog/oflog.h>
#include <dcmtk/dcmjpeg/djdecode.h>
#include <dcmtk/dcmjpls/djdecode.h>

#include <itkObject.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstring>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <sstream>
#include <type_traits>

#include "dicom_internal.h"
#include "jpeg2000.h"
#include "vobj/core/error.h"
#include "vobj/core/parallel.h"
#include "vobj/core/voxel_ranges.h"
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
    itk::Object::GlobalWarningDisplayOff();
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

// DCMTK throws standard exceptions too (a std::length_error for a string sized by a
// corrupt length, ...): they become typed errors naming the file, as any decoder failure does.
template <class F>
auto guarded(const DicomFile& f, F&& fn) {
  try {
    return fn();
  } catch (const Error&) {
    throw;
  } catch (const std::bad_alloc&) {
    fail(f, "not enough memory to decode the pixel data");
  } catch (const std::exception& e) {
    fail(f, std::string("the decoder failed: ") + e.what());
  }
}

bool isJpeg2000(const std::string& uid) {
  return uid == "1.2.840.10008.1.2.4.90" || uid == "1.2.840.10008.1.2.4.91" || uid == "1.2.840.10008.1.2.4.92" ||
         uid == "1.2.840.10008.1.2.4.93";
}

// Stored value of raw bits: shift down to BitsStored, mask, sign-extend (branch-free, so the
// per-voxel loops below vectorise).
struct BitUnpack {
  int shift;
  std::uint32_t mask, sign;
  explicit BitUnpack(const DicomFile& f)
      : shift(f.highBit + 1 - f.bitsStored),
        mask(f.bitsStored >= 32 ? 0xFFFFFFFFu : ((1u << f.bitsStored) - 1u)),
        sign(f.pixelRepresentation == 1 ? (1u << (f.bitsStored - 1)) : 0u) {}
  std::int64_t stored(std::uint32_t raw) const {
    const std::uint32_t v = (raw >> shift) & mask;
    return std::int64_t(v ^ sign) - std::int64_t(sign);
  }
  double operator()(std::uint32_t raw) const { return double(stored(raw)); }
};

// Image size and components a compressed frame's own stream states.
struct StreamHeader {
  unsigned width = 0, height = 0, components = 0;
  unsigned bits = 0;  // JPEG 2000: the first component's precision; 0 where not read
};

// JPEG (ITU-T T.81 B.2.2) and JPEG-LS (T.87): the frame header SOFn / SOF55 after SOI, before the
// first scan. Null when the bytes hold no such header before SOS or their end; height 0 means
// "defined later by a DNL marker".
std::optional<StreamHeader> jpegHeader(const Uint8* p, std::size_t n) {
  if (n < 4 || p[0] != 0xFF || p[1] != 0xD8) return std::nullopt;
  std::size_t i = 2;
  while (i + 1 < n) {
    if (p[i] != 0xFF) return std::nullopt;  // segments follow each other directly
    while (i + 1 < n && p[i + 1] == 0xFF) ++i;  // fill bytes
    if (i + 1 >= n) return std::nullopt;
    const Uint8 m = p[i + 1];
    i += 2;
    if (m == 0x01 || (m >= 0xD0 && m <= 0xD8)) continue;  // TEM, RSTn, SOI: no length
    if (m == 0xDA || m == 0xD9) return std::nullopt;      // SOS or EOI before any frame header
    if (i + 2 > n) return std::nullopt;
    const std::size_t len = (std::size_t(p[i]) << 8) | p[i + 1];
    if (len < 2 || i + len > n) return std::nullopt;
    const bool sof = (m >= 0xC0 && m <= 0xCF && m != 0xC4 && m != 0xC8 && m != 0xCC) || m == 0xF7;
    if (sof) {
      if (len < 8) return std::nullopt;
      StreamHeader h;
      h.height = (unsigned(p[i + 3]) << 8) | p[i + 4];
      h.width = (unsigned(p[i + 5]) << 8) | p[i + 6];
      h.components = p[i + 7];
      return h;
    }
    i += len;
  }
  return std::nullopt;
}

// JPEG 2000: the SIZ of the codestream (or of a JP2 file's), read by OpenJPEG, which decodes
// nothing.
std::optional<StreamHeader> jpeg2000Header(const Uint8* p, std::size_t n, std::string& why) {
  const std::optional<detail::J2kInfo> info = detail::readJ2kHeader(p, n, why);
  if (!info) return std::nullopt;
  StreamHeader h;
  h.width = info->width;
  h.height = info->height;
  h.components = info->components;
  h.bits = info->precision;
  return h;
}

// RLE (PS3.5 G): a frame is one fragment, a 64-byte header of segment count and offsets, then
// one PackBits segment per byte plane, each of exactly Rows x Columns bytes. Decoded here with
// DCMTK's own decoder into a buffer of exactly that size: an overflow or a short segment means
// Rows or Columns disagree with the data (DCMTK's codec would decode it skewed, or pad it).
void checkRleFrame(const DicomFile& f, const Uint8* p, std::size_t n, unsigned long frame) {
  const std::string what = "RLE frame " + std::to_string(frame);
  if (n < 64) fail(f, what + " is shorter than its 64-byte header");
  const auto u32 = [&](std::size_t at) {
    return std::uint32_t(p[at]) | (std::uint32_t(p[at + 1]) << 8) | (std::uint32_t(p[at + 2]) << 16) |
           (std::uint32_t(p[at + 3]) << 24);
  };
  const std::uint32_t segments = u32(0);
  const std::uint32_t expected = std::uint32_t(f.samplesPerPixel) * std::uint32_t(f.bitsAllocated / 8);
  if (segments != expected)
    fail(f, what + " has " + std::to_string(segments) + " segments; SamplesPerPixel x BitsAllocated/8 need " +
                std::to_string(expected),
         "(0028,0002) SamplesPerPixel");
  const std::size_t planeBytes = std::size_t(f.rows) * std::size_t(f.columns);
  for (std::uint32_t k = 0; k < segments && k < 15; ++k) {
    const std::size_t a = u32(4 + 4 * k), b = k + 1 < segments ? u32(8 + 4 * k) : n;
    if (a < 64 || a > b || b > n) fail(f, what + ": segment " + std::to_string(k) + " lies outside the fragment");
    DcmRLEDecoder dec(planeBytes);
    std::vector<Uint8> in(p + a, p + b);  // decompress() takes a non-const pointer
    (void)dec.decompress(in.data(), in.size());
    if (dec.fail() || dec.size() != planeBytes)
      fail(f, what + ": segment " + std::to_string(k) + (dec.fail() ? " decodes to more than" : " decodes to fewer than") +
                  " Rows x Columns = " + std::to_string(planeBytes) + " bytes: Rows or Columns disagree with the data",
           "(0028,0011) Columns");
  }
}

// Whether a fragment begins a compressed frame: a JPEG stream (SOI), a JPEG 2000 codestream (SOC)
// or a JP2 file (its signature box).
bool startsStream(const Uint8* bytes, std::size_t n) {
  return (n >= 4 && bytes[0] == 0xFF && (bytes[1] == 0xD8 || bytes[1] == 0x4F)) ||
         (n >= 8 && bytes[0] == 0 && bytes[1] == 0 && bytes[2] == 0 && bytes[3] == 0x0C && bytes[4] == 0x6A);
}

// Reads f whole into ff and finds its Pixel Data element: a typed error naming the file when it
// cannot be read (truncated, a length past its end) or has no pixel data.
void openPixelData(const DicomFile& f, DcmFileFormat& ff, DcmDataset*& ds, DcmElement*& px) {
  const OFCondition st = ff.loadFile(f.path.c_str());
  if (st.bad())
    fail(f,
         std::string("cannot read pixel data: ") + st.text() + " (truncated file or a length past its end)",
         "");
  ds = ff.getDataset();
  px = nullptr;
  if (ds->findAndGetElement(DCM_PixelData, px).bad() || !px) fail(f, "missing: no pixel data in the file");
}

// Before decoding encapsulated JPEG, JPEG-LS, JPEG 2000 or RLE pixel data: every frame's stream
// must state the Rows, Columns and SamplesPerPixel of the header, and there must be as many
// frames as NumberOfFrames says. The decoders size their output from those tags, so a stream of
// another size was decoded into the wrong pixels without a word (JPEG lossless with Columns
// doubled: half the image zero; RLE with Columns one too small: every row shifted) or written
// past the end of the buffer (GDCM's JPEG 2000 decoder, used before OpenJPEG, with Columns 2). A frame starts a fragment (PS3.5 A.4): with one fragment per frame
// (the usual case, and RLE's rule) every frame is checked, else the first one.
void checkStreamHeaders(const DicomFile& f, DcmDataset* ds, DcmElement* px) {
  const std::string& ts = f.transferSyntaxUid;
  const bool jpeg2000 = isJpeg2000(ts);
  const bool jpeg = ts.rfind("1.2.840.10008.1.2.4.", 0) == 0 && !jpeg2000;
  const bool rle = ts == "1.2.840.10008.1.2.5";
  if (!jpeg && !jpeg2000 && !rle) return;  // deflate and others: not encapsulated frames
  auto* pixData = dynamic_cast<DcmPixelData*>(px);
  DcmPixelSequence* seq = nullptr;
  if (!pixData || pixData->getEncapsulatedRepresentation(ds->getOriginalXfer(), nullptr, seq).bad() || !seq)
    fail(f, "compressed pixel data is not encapsulated");
  const unsigned long fragments = seq->card() > 0 ? seq->card() - 1 : 0;  // item 0: offset table
  const unsigned long frames = static_cast<unsigned long>(f.numberOfFrames);
  if (fragments == 0) fail(f, "compressed pixel data has no fragments");
  if (fragments < frames || (rle && fragments != frames))
    fail(f, std::to_string(fragments) + " fragment(s) cannot hold the " + std::to_string(frames) +
                " frame(s) of (0028,0008) NumberOfFrames" + (rle ? " (RLE: one fragment per frame)" : ""),
         "(0028,0008) NumberOfFrames");
  const unsigned long checked = fragments == frames ? fragments : 1;
  unsigned long starts = 0;  // fragments that begin a JPEG or JPEG 2000 stream
  for (unsigned long frame = 0; frame < fragments; ++frame) {
    DcmPixelItem* item = nullptr;
    Uint8* bytes = nullptr;
    if (seq->getItem(item, frame + 1).bad() || !item) fail(f, "cannot read fragment " + std::to_string(frame));
    const std::size_t n = item->getLength();
    if (n == 0 || item->getUint8Array(bytes).bad() || !bytes) {
      if (frame < checked) fail(f, "the fragment of frame " + std::to_string(frame) + " is empty");
      continue;
    }
    if (!rle && startsStream(bytes, n)) ++starts;
    if (frame >= checked) continue;
    if (rle) {
      checkRleFrame(f, bytes, n, frame);
      continue;
    }
    std::string why;
    const std::optional<StreamHeader> h = jpeg2000 ? jpeg2000Header(bytes, n, why) : jpegHeader(bytes, n);
    const std::string what = std::string(jpeg2000 ? "JPEG 2000" : "JPEG") + " stream of frame " + std::to_string(frame);
    if (!h) fail(f, what + " has no readable image header" + (why.empty() ? "" : " (" + why + ")"));
    const auto mismatch = [&](const char* tag, int header) {
      fail(f, what + " holds " + std::to_string(h->width) + " x " + std::to_string(h->height) + " pixels of " +
                  std::to_string(h->components) + " component(s); the header's " + tag + " is " + std::to_string(header),
           tag);
    };
    if (h->width != unsigned(f.columns)) mismatch("(0028,0011) Columns", f.columns);
    if (h->height != 0 && h->height != unsigned(f.rows)) mismatch("(0028,0010) Rows", f.rows);
    if (h->components != unsigned(f.samplesPerPixel)) mismatch("(0028,0002) SamplesPerPixel", f.samplesPerPixel);
    // Samples deeper than BitsAllocated cannot be the header's values.
    if (jpeg2000 && (h->bits == 0 || h->bits > unsigned(f.bitsAllocated)))
      fail(f, what + " holds " + std::to_string(h->bits) + "-bit samples; (0028,0100) BitsAllocated is " +
                  std::to_string(f.bitsAllocated),
           "(0028,0100) BitsAllocated");
  }
  // More streams than frames: NumberOfFrames too small would drop frames.
  if (!rle && starts > frames)
    fail(f, std::to_string(starts) + " compressed frames, (0028,0008) NumberOfFrames says " + std::to_string(frames),
         "(0028,0008) NumberOfFrames");
}

// Uncompressed pixel data holds what Rows x Columns x NumberOfFrames x SamplesPerPixel x
// BitsAllocated/8 say, plus one pad byte when that is odd (PS3.5 7.1.1). Whole frames more mean
// a NumberOfFrames too small, which would drop frames: an error. Other extra bytes are trailing
// padding in some files (pydicom's MR_small_padded.dcm), but also what a Columns or Rows one too
// small leaves over, which reads every row shifted: a warning, carried into the volume's.
void checkExtraBytes(const DicomFile& f, std::size_t have, std::size_t need, std::size_t frameBytes,
                     std::vector<std::string>* warnings) {
  if (have <= need + (need & 1u)) return;
  const std::size_t extra = have - need;
  const std::string counts = "has " + std::to_string(have) + " bytes, " + std::to_string(extra) +
                             " more than Rows x Columns x NumberOfFrames x SamplesPerPixel x BitsAllocated/8 need (" +
                             std::to_string(need) + ")";
  if (frameBytes > 0 && extra % frameBytes == 0)
    fail(f, counts + ": " + std::to_string(extra / frameBytes) + " frame(s) more than (0028,0008) NumberOfFrames says",
         "(0028,0008) NumberOfFrames");
  if (warnings)
    warnings->push_back(f.path.string() + ": PixelData " + counts +
                        "; the extra bytes are ignored (trailing padding, or a Rows or Columns value that disagrees with the data)");
}

// Samples of one decoded frame as doubles: the stream's values, or for an unsigned stream under
// PixelRepresentation 1 two's-complement values of BitsStored bits (pydicom's
// J2K_pixelrep_mismatch.dcm: a CT whose -2000 padding the stream states as 6192), sign-extended as
// the header says, as pydicom does. RGB becomes Rec. 601 luminance.
void appendFrame(const detail::J2kImage& image, const BitUnpack* headerSign, std::vector<double>& out) {
  const auto value = [&](std::size_t c, std::size_t i) {
    const std::int32_t v = image.planes[c][i];
    if (image.info.isSigned) return double(v);
    return headerSign ? double(headerSign->stored(std::uint32_t(v))) : double(std::uint32_t(v));
  };
  const std::size_t pixels = std::size_t(image.info.width) * image.info.height;
  if (image.planes.size() == 3)
    for (std::size_t i = 0; i < pixels; ++i) out.push_back(0.299 * value(0, i) + 0.587 * value(1, i) + 0.114 * value(2, i));
  else
    for (std::size_t i = 0; i < pixels; ++i) out.push_back(value(0, i));
}

std::vector<double> decodeJpeg2000(const DicomFile& f, DcmDataset* ds, DcmElement* px) {
  auto* pixData = dynamic_cast<DcmPixelData*>(px);
  DcmPixelSequence* seq = nullptr;
  if (!pixData || pixData->getEncapsulatedRepresentation(ds->getOriginalXfer(), nullptr, seq).bad() || !seq)
    fail(f, "compressed pixel data is not encapsulated");
  const unsigned comps = unsigned(f.samplesPerPixel);
  if (comps != 1 && comps != 3) fail(f, "JPEG 2000 image has " + std::to_string(comps) + " components", "(0028,0002) SamplesPerPixel");
  const std::size_t frames = std::size_t(f.numberOfFrames);
  const std::size_t fragments = seq->card() > 0 ? seq->card() - 1 : 0;  // item 0: offset table
  // Frames from fragments (PS3.5 A.4): one each, all of them for a single frame, else a new frame
  // at each fragment that starts a codestream (SOC) or a JP2 file.
  std::vector<std::string> streams;
  for (std::size_t k = 0; k < fragments; ++k) {
    DcmPixelItem* item = nullptr;
    Uint8* bytes = nullptr;
    if (seq->getItem(item, Uint32(k + 1)).bad() || !item) fail(f, "cannot read fragment " + std::to_string(k));
    const std::size_t n = item->getLength();
    if (n == 0 || item->getUint8Array(bytes).bad() || !bytes) continue;
    const bool starts = startsStream(bytes, n);
    const bool newFrame = streams.empty() || (fragments == frames) || (frames > 1 && starts);
    if (newFrame) streams.emplace_back();
    streams.back().append(reinterpret_cast<const char*>(bytes), n);
  }
  if (streams.size() != frames)
    fail(f, std::to_string(streams.size()) + " JPEG 2000 codestream(s), (0028,0008) NumberOfFrames says " + std::to_string(frames),
         "(0028,0008) NumberOfFrames");
  const std::size_t pixels = std::size_t(f.rows) * std::size_t(f.columns);
  std::vector<double> out;
  out.reserve(pixels * frames);
  DicomFile unshifted = f;  // codestream samples are not shifted by HighBit
  unshifted.highBit = f.bitsStored - 1;
  const BitUnpack headerSign(unshifted);
  for (std::size_t frame = 0; frame < frames; ++frame) {
    const std::string& stream = streams[frame];
    std::string why;
    const std::optional<detail::J2kImage> image =
        detail::decodeJ2k(reinterpret_cast<const std::uint8_t*>(stream.data()), stream.size(), why);
    const std::string what = "JPEG 2000 frame " + std::to_string(frame);
    if (!image) fail(f, what + " does not decode: " + why);
    const detail::J2kInfo& in = image->info;
    if (in.width != unsigned(f.columns) || in.height != unsigned(f.rows) || in.components != comps)
      fail(f, what + " decodes to " + std::to_string(in.width) + " x " + std::to_string(in.height) + " pixels of " +
                  std::to_string(in.components) + " component(s), not the header's Columns x Rows x SamplesPerPixel",
           "(0028,0011) Columns");
    if (in.precision > unsigned(f.bitsAllocated))
      fail(f, what + " holds " + std::to_string(in.precision) + "-bit samples; (0028,0100) BitsAllocated is " +
                  std::to_string(f.bitsAllocated),
           "(0028,0100) BitsAllocated");
    appendFrame(*image, !in.isSigned && f.pixelRepresentation == 1 ? &headerSign : nullptr, out);
  }
  return out;
}

}  // namespace

std::string transferSyntaxName(const std::string& uid) {
  DcmXfer x(uid.c_str());
  if (x.getXfer() == EXS_Unknown) return uid;
  return x.getXferName();
}

namespace {
std::vector<double> decodeStoredFrames(const DicomFile& f, std::vector<std::string>* warnings);
}  // namespace

std::vector<double> decodeFrames(const DicomFile& f, std::vector<std::string>* warnings) {
  if (!f.mosaic) return guarded(f, [&] { return decodeStoredFrames(f, warnings); });
  // A mosaic: the stored image is decoded whole, then cut into its tiles, row by row of tiles.
  DicomFile stored = f;
  stored.rows = f.mosaic->storedRows;
  stored.columns = f.mosaic->storedColumns;
  stored.mosaic.reset();
  const std::vector<double> image = guarded(f, [&] { return decodeStoredFrames(stored, warnings); });
  const std::size_t tr = std::size_t(f.rows), tc = std::size_t(f.columns), sc = std::size_t(stored.columns);
  std::vector<double> out(tr * tc * std::size_t(f.mosaic->tiles));
  for (int k = 0; k < f.mosaic->tiles; ++k) {
    const std::size_t row0 = std::size_t(k / f.mosaic->perRow) * tr, col0 = std::size_t(k % f.mosaic->perRow) * tc;
    for (std::size_t y = 0; y < tr; ++y)
      std::copy_n(image.data() + (row0 + y) * sc + col0, tc, out.data() + (std::size_t(k) * tr + y) * tc);
  }
  return out;
}

namespace {
// Stored values (bits unpacked, sign extended) of the first `count` samples of 8-, 16- or 32-bit
// pixel data, in the order they are stored.
std::vector<double> unpackSamples(const DicomFile& f, DcmElement* px, const DcmXfer& xfer, std::size_t count) {
  const BitUnpack unpack(f);
  std::vector<double> out(count);
  if (f.bitsAllocated == 8) {
    Uint8* p = nullptr;
    if (px->getUint8Array(p).bad() || !p) fail(f, "cannot access 8-bit pixel data");
    for (std::size_t i = 0; i < count; ++i) out[i] = unpack(p[i]);
  } else if (f.bitsAllocated == 16) {
    Uint16* p = nullptr;
    if (px->getUint16Array(p).bad() || !p) fail(f, "cannot access 16-bit pixel data");
    for (std::size_t i = 0; i < count; ++i) out[i] = unpack(p[i]);
  } else if (xfer.getByteOrder() == EBO_BigEndian && px->getVR() == EVR_OW) {
    // DCMTK swapped the big-endian data as 16-bit words: the high word comes first.
    Uint16* w = nullptr;
    if (px->getUint16Array(w).bad() || !w) fail(f, "cannot access 32-bit pixel data");
    for (std::size_t i = 0; i < count; ++i) out[i] = unpack((std::uint32_t(w[2 * i]) << 16) | w[2 * i + 1]);
  } else {
    if (xfer.getByteOrder() == EBO_BigEndian) fail(f, "32-bit big-endian pixel data with VR OB is not supported");
    Uint8* p = nullptr;
    if (px->getUint8Array(p).bad() || !p) fail(f, "cannot access 32-bit pixel data");
    for (std::size_t i = 0; i < count; ++i) {
      std::uint32_t v;
      std::memcpy(&v, p + 4 * i, 4);
      out[i] = unpack(v);
    }
  }
  return out;
}

// PS3.5 8.1.1: 1-bit pixels are packed eight to a byte, first pixel in the least significant
// bit, and frames follow each other without padding (frame k starts at bit k*Rows*Columns).
// A big-endian OW value was swapped to host order as 16-bit words by DCMTK, which gives the
// little-endian byte stream the rule is stated for.
std::vector<double> unpackOneBit(const DicomFile& f, DcmElement* px, const DcmXfer& xfer, std::size_t pixels,
                                 std::vector<std::string>* warnings) {
  if (f.samplesPerPixel != 1) fail(f, "1-bit pixel data must have one sample per pixel", "(0028,0002) SamplesPerPixel");
  const std::size_t have = px->getLength();
  const std::size_t need = (pixels + 7) / 8;
  if (have < need)
    fail(f, "has " + std::to_string(have) + " bytes, Rows x Columns x NumberOfFrames bits need " + std::to_string(need));
  if (!xfer.isEncapsulated()) checkExtraBytes(f, have, need, 0, warnings);
  Uint8* p = nullptr;
  if (px->getUint8Array(p).bad() || !p) fail(f, "cannot access 1-bit pixel data");
  std::vector<double> out(pixels);
  for (std::size_t i = 0; i < pixels; ++i) out[i] = double((p[i >> 3] >> (i & 7)) & 1u);
  return out;
}

// Luminance of three-sample pixels: Y itself for YBR images, Rec. 601 weights for RGB.
std::vector<double> luminance(const DicomFile& f, const std::vector<double>& raw, const std::string& photometric,
                              Uint16 planar) {
  const std::size_t framePixels = std::size_t(f.rows) * std::size_t(f.columns);
  std::vector<double> out(framePixels * std::size_t(f.numberOfFrames));
  const bool ybr422 = photometric == "YBR_FULL_422";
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

std::vector<double> decodeStoredFrames(const DicomFile& f, std::vector<std::string>* warnings) {
  detail::registerCodecs();
  const std::size_t framePixels = std::size_t(f.rows) * std::size_t(f.columns);
  const std::size_t pixels = framePixels * std::size_t(f.numberOfFrames);
  const std::size_t bytesPer = std::size_t(f.bitsAllocated / 8);
  const std::string tsName = transferSyntaxName(f.transferSyntaxUid) + " (" + f.transferSyntaxUid + ")";

  DcmFileFormat ff;
  DcmDataset* ds = nullptr;
  DcmElement* px = nullptr;
  openPixelData(f, ff, ds, px);

  const DcmXfer xfer(ds->getOriginalXfer());
  if (xfer.isEncapsulated()) checkStreamHeaders(f, ds, px);
  // DCMTK has no free JPEG 2000 codec; OpenJPEG decodes the codestreams, after the stream check above
  // (a truncated or empty codestream is a typed error, never a partial image).
  if (isJpeg2000(f.transferSyntaxUid)) return decodeJpeg2000(f, ds, px);
  if (xfer.isEncapsulated()) {
    const OFCondition c = ds->chooseRepresentation(EXS_LittleEndianExplicit, nullptr);
    if (c.bad() || !ds->canWriteXfer(EXS_LittleEndianExplicit))
      fail(f, "cannot decode transfer syntax " + tsName + ": " + (c.bad() ? c.text() : "no decoder"));
    if (ds->findAndGetElement(DCM_PixelData, px).bad() || !px) fail(f, "missing after decompression");
  }
  if (f.bitsAllocated == 1) return unpackOneBit(f, px, xfer, pixels, warnings);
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
  if (!xfer.isEncapsulated()) checkExtraBytes(f, have, needBytes, needBytes / std::size_t(f.numberOfFrames), warnings);
  if (samples == 3) return luminance(f, unpackSamples(f, px, xfer, have / bytesPer), photometric, planar);
  return unpackSamples(f, px, xfer, pixels);
}
}  // namespace

namespace {

// Where one decoded frame goes: stored values of an integer type, or physical values as float.
struct FrameTarget {
  int frame = 0;
  VoxelType type = VoxelType::Float32;
  void* dst = nullptr;  // Rows x Columns elements of `type`
  double slope = 1.0, intercept = 0.0;
};

template <class Dst, class Src>
void putStored(const Src* in, std::size_t n, const BitUnpack& u, Dst* out) {
  for (std::size_t p = 0; p < n; ++p) out[p] = Dst(u.stored(std::uint32_t(in[p])));
}

// Raw samples (native byte order) of one frame -> target, masked and sign-extended on the way.
// `in` may be the target's own memory (same element size): each element is read before written.
template <class Src>
void writeRaw(const Src* in, std::size_t n, const BitUnpack& u, const FrameTarget& t) {
  switch (t.type) {
    case VoxelType::UInt8: putStored(in, n, u, static_cast<std::uint8_t*>(t.dst)); break;
    case VoxelType::Int16: putStored(in, n, u, static_cast<std::int16_t*>(t.dst)); break;
    case VoxelType::UInt16: putStored(in, n, u, static_cast<std::uint16_t*>(t.dst)); break;
    case VoxelType::Float32: {
      // In double, then rounded once: the same float whichever path decoded the frame.
      float* o = static_cast<float*>(t.dst);
      for (std::size_t p = 0; p < n; ++p) o[p] = float(double(u.stored(std::uint32_t(in[p]))) * t.slope + t.intercept);
      break;
    }
  }
}

// Stored values already unpacked (decodeFrames) -> target. Rounded, not truncated: colour
// luminance is fractional, and truncation would darken every voxel by up to one step.
void writeStored(const double* in, std::size_t n, const FrameTarget& t) {
  auto put = [&](auto* o) {
    using T = std::remove_pointer_t<decltype(o)>;
    for (std::size_t p = 0; p < n; ++p) o[p] = T(std::nearbyint(in[p]));
  };
  switch (t.type) {
    case VoxelType::UInt8: put(static_cast<std::uint8_t*>(t.dst)); break;
    case VoxelType::Int16: put(static_cast<std::int16_t*>(t.dst)); break;
    case VoxelType::UInt16: put(static_cast<std::uint16_t*>(t.dst)); break;
    case VoxelType::Float32:
      for (std::size_t p = 0; p < n; ++p) static_cast<float*>(t.dst)[p] = float(in[p] * t.slope + t.intercept);
      break;
  }
}

void decodeViaFrames(const DicomFile& f, const std::vector<FrameTarget>& targets, std::vector<std::string>* warnings) {
  const std::vector<double> values = decodeFrames(f, warnings);
  const std::size_t n = std::size_t(f.rows) * std::size_t(f.columns);
  for (const auto& t : targets) writeStored(values.data() + n * std::size_t(t.frame), n, t);
}

// Greyscale 8/16/32-bit frames of one file straight into their targets: one file read, no
// intermediate volume-sized buffers. Compressed frames are decoded one by one with
// DcmPixelData::getUncompressedFrame (DCMTK's codec list is guarded by a read lock and the RLE,
// JPEG and JPEG-LS decoders keep their state per call, so files decode concurrently). Returns false
// when DCMTK's frame decoder declines, so the caller can take the whole-dataset path, which gives the
// typed error when that fails too.
bool decodeGreyDirect(const DicomFile& f, std::vector<FrameTarget> targets, std::vector<std::string>* warnings) {
  const std::size_t n = std::size_t(f.rows) * std::size_t(f.columns);
  const std::size_t bytesPer = std::size_t(f.bitsAllocated / 8);
  const std::size_t frameBytes = n * bytesPer;
  DcmFileFormat ff;
  DcmDataset* ds = nullptr;
  DcmElement* px = nullptr;
  openPixelData(f, ff, ds, px);
  const DcmXfer xfer(ds->getOriginalXfer());
  const BitUnpack unpack(f);
  std::sort(targets.begin(), targets.end(), [](const FrameTarget& a, const FrameTarget& b) { return a.frame < b.frame; });

  auto write = [&](const void* raw, const FrameTarget& t) {
    if (bytesPer == 1) writeRaw(static_cast<const std::uint8_t*>(raw), n, unpack, t);
    else if (bytesPer == 2) writeRaw(static_cast<const std::uint16_t*>(raw), n, unpack, t);
    else writeRaw(static_cast<const std::uint32_t*>(raw), n, unpack, t);
  };

  if (xfer.isEncapsulated()) {
    checkStreamHeaders(f, ds, px);
    auto* pixData = dynamic_cast<DcmPixelData*>(px);
    if (!pixData) return false;
    // One frame of scratch per thread, reused across files (large allocations cost page faults).
    thread_local std::vector<std::uint64_t> scratch;
    const std::size_t bufBytes = (frameBytes + 1) / 2 * 2;  // DCMTK wants an even buffer size
    Uint32 startFragment = 0;
    int next = 0;  // frame whose first fragment startFragment names
    for (const auto& t : targets) {
      if (t.frame != next) startFragment = 0;  // skipped frames: let DCMTK find the fragment
      // Decode in place when the target has the raw element size and room for DCMTK's padding.
      const bool inPlace = t.type != VoxelType::Float32 && voxelSize(t.type) == bytesPer && bufBytes == frameBytes;
      void* buf = t.dst;
      if (!inPlace) {
        if (scratch.size() * 8 < bufBytes) scratch.resize(bufBytes / 8 + 1);
        buf = scratch.data();
      }
      OFString colorModel;
      const OFCondition c = pixData->getUncompressedFrame(ds, Uint32(t.frame), startFragment, buf, Uint32(bufBytes), colorModel);
      if (c.bad()) return false;
      write(buf, t);
      next = t.frame + 1;
    }
    return true;
  }

  const std::size_t frames = std::size_t(f.numberOfFrames);
  const std::size_t have = px->getLength();
  if (have < frameBytes * frames)
    fail(f, "has " + std::to_string(have) + " bytes, Rows x Columns x NumberOfFrames x SamplesPerPixel x BitsAllocated/8 needs " +
                std::to_string(frameBytes * frames));
  checkExtraBytes(f, have, frameBytes * frames, frameBytes, warnings);
  if (bytesPer == 1) {
    Uint8* p = nullptr;
    if (px->getUint8Array(p).bad() || !p) fail(f, "cannot access 8-bit pixel data");
    for (const auto& t : targets) write(p + n * std::size_t(t.frame), t);
  } else if (bytesPer == 2) {
    Uint16* p = nullptr;
    if (px->getUint16Array(p).bad() || !p) fail(f, "cannot access 16-bit pixel data");
    for (const auto& t : targets) write(p + n * std::size_t(t.frame), t);
  } else {
    if (xfer.getByteOrder() == EBO_BigEndian) return false;  // word order handled by decodeFrames
    Uint8* p = nullptr;
    if (px->getUint8Array(p).bad() || !p) fail(f, "cannot access 32-bit pixel data");
    std::vector<std::uint32_t> words(n);
    for (const auto& t : targets) {
      std::memcpy(words.data(), p + 4 * n * std::size_t(t.frame), 4 * n);
      write(words.data(), t);
    }
  }
  return true;
}

void decodeInto(const DicomFile& f, const std::vector<FrameTarget>& targets, std::vector<std::string>* warnings) {
  detail::registerCodecs();
  const bool direct = f.samplesPerPixel == 1 && f.bitsAllocated >= 8 && !isJpeg2000(f.transferSyntaxUid) && !f.mosaic;
  // The direct path's warnings stay only when it decodes (else the whole-dataset path repeats them).
  std::vector<std::string> directWarnings;
  if (direct && guarded(f, [&] { return decodeGreyDirect(f, targets, &directWarnings); })) {
    if (warnings) warnings->insert(warnings->end(), directWarnings.begin(), directWarnings.end());
    return;
  }
  guarded(f, [&] { decodeViaFrames(f, targets, warnings); });
}

bool sameRescale(const DicomVolumePlan& plan) {
  for (const auto& s : plan.slices)
    if (s.slope != plan.slices.front().slope || s.intercept != plan.slices.front().intercept) return false;
  return true;
}

// Stored values keep their type when one rescale serves every slice; otherwise physical floats.
VoxelType storedTypeOf(const DicomScan& scan, const DicomVolumePlan& plan) {
  const DicomFile& first = scan.files[std::size_t(plan.slices.front().file)];
  for (const auto& s : plan.slices) {
    const DicomFile& f = scan.files[std::size_t(s.file)];
    if (f.bitsAllocated != first.bitsAllocated || f.bitsStored != first.bitsStored ||
        f.pixelRepresentation != first.pixelRepresentation)
      return VoxelType::Float32;
  }
  if (!sameRescale(plan) || !plan.resampleAt.empty() || first.bitsStored > 16) return VoxelType::Float32;
  if (first.pixelRepresentation == 1) return VoxelType::Int16;
  return first.bitsStored <= 8 ? VoxelType::UInt8 : VoxelType::UInt16;
}

// Decodes f's frames into their targets; when that fails, a copy of the instance with the same
// header (DicomFile::alternates) rewrites every target instead, saying so in `warnings`. `decoded`
// is called with the targets once they hold their values.
template <class Decoded>
void decodeOrAlternate(const DicomFile& f, const std::vector<FrameTarget>& targets,
                       std::vector<std::string>& warnings, const Decoded& decoded) {
  try {
    try {
      decodeInto(f, targets, &warnings);
      decoded(targets);
    } catch (const std::bad_alloc&) {
      fail(f, "not enough memory to decode the pixel data");
    }
  } catch (const DicomError& e) {
    for (const DicomFile& a : f.alternates) {
      std::vector<std::string> alternateWarnings;
      try {
        decodeInto(a, targets, &alternateWarnings);
      } catch (const DicomError&) {
        continue;
      }
      decoded(targets);
      warnings = std::move(alternateWarnings);
      warnings.push_back("the pixel data of " + f.path.string() + " could not be decoded (" + e.message() +
                         "): its duplicate " + a.path.string() +
                         " (same SOPInstanceUID and header) was used");
      return;
    }
    throw;
  }
}

}  // namespace

Volume loadPlan(const DicomScan& scan, const DicomVolumePlan& plan, int threads,
                const DecodeProgress& progress) {
  if (plan.slices.empty())
    throw DicomError("volume has no slices", ErrorContext{plan.metadata.sourcePath, "", ""});
  const bool resample = !plan.resampleAt.empty();
  const VoxelType type = storedTypeOf(scan, plan);
  // Every voxel is written below (each slice decoded, or resampled), so no zero fill.
  // A singular grid (coincident slice positions, a zero spacing) names the series' files.
  Volume vol = [&] {
    try {
      return Volume(plan.dims, type, plan.worldFromVoxel, VoxelInit::Uninitialized);
    } catch (const GeometryError& e) {
      throw DicomError(e.message(), ErrorContext{plan.metadata.sourcePath, "(0020,0032) ImagePositionPatient", ""});
    }
  }();
  vol.metadata = plan.metadata;
  if (type != VoxelType::Float32) {
    vol.rescaleSlope = plan.slices.front().slope;
    vol.rescaleIntercept = plan.slices.front().intercept;
  } else if (!sameRescale(plan)) {
    vol.metadata.warnings.push_back("RescaleSlope/Intercept vary between slices: stored as float physical values");
  }

  const std::size_t framePixels = std::size_t(plan.dims.x) * std::size_t(plan.dims.y);
  const int nSrc = int(plan.slices.size());
  std::vector<float> src;  // physical values of the source slices when resampling
  if (resample) src.resize(framePixels * std::size_t(nSrc));
  std::byte* out = vol.rawBytes().data();
  // Source slices per file, so a multi-frame file is read once; each frame lands in its slice.
  std::map<int, std::vector<FrameTarget>> byFile;
  for (int k = 0; k < nSrc; ++k) {
    const DicomSliceRef& s = plan.slices[std::size_t(k)];
    FrameTarget t;
    t.frame = s.frame;
    t.slope = s.slope;
    t.intercept = s.intercept;
    if (resample) {
      t.type = VoxelType::Float32;
      t.dst = src.data() + framePixels * std::size_t(k);
    } else {
      t.type = type;
      t.dst = out + framePixels * std::size_t(k) * voxelSize(type);
    }
    byFile[s.file].push_back(t);
  }
  // Block ranges of each decoded slice while it is in cache (voxel_ranges.h): the renderers'
  // octrees then need no pass over the voxels.
  auto ranges = std::make_shared<VoxelRanges>(plan.dims, type);
  const std::size_t sliceBytes = framePixels * voxelSize(type);
  const auto addRanges = [&](const std::vector<FrameTarget>& targets) {
    if (resample) return;
    for (const FrameTarget& t : targets) {
      const std::size_t at = std::size_t(static_cast<std::byte*>(t.dst) - out);
      ranges->addSlice(int(at / sliceBytes), t.dst);
    }
  };
  std::vector<std::pair<int, std::vector<FrameTarget>>> jobs(byFile.begin(), byFile.end());
  std::vector<std::vector<std::string>> jobWarnings(jobs.size());
  std::mutex progressMutex;
  int decoded = 0;
  std::atomic<bool> stopped{false};
  const auto report = [&] {
    if (!progress) return;
    std::lock_guard<std::mutex> lock(progressMutex);
    if (!progress(++decoded, int(jobs.size()))) stopped = true;
  };
  parallelFor(
      0, std::int64_t(jobs.size()),
      [&](std::int64_t j) {
        if (stopped) throw LoadCancelled("loading cancelled", ErrorContext{plan.metadata.sourcePath, "", ""});
        const DicomFile& f = scan.files[std::size_t(jobs[std::size_t(j)].first)];
        if (f.rows != plan.dims.y || f.columns != plan.dims.x)
          fail(f, "Rows/Columns differ from the rest of the volume", "(0028,0010) Rows");
        decodeOrAlternate(f, jobs[std::size_t(j)].second, jobWarnings[std::size_t(j)],
                          [&](const std::vector<FrameTarget>& targets) {
                            addRanges(targets);
                            report();
                          });
      },
      threads);
  // A stop asked at the last file: no job was left to notice it.
  if (stopped) throw LoadCancelled("loading cancelled", ErrorContext{plan.metadata.sourcePath, "", ""});
  for (const auto& w : jobWarnings) vol.metadata.warnings.insert(vol.metadata.warnings.end(), w.begin(), w.end());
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
          ranges->addSlice(int(k), dst);
        },
        threads);
  }
  if (ranges->complete()) vol.setRanges(std::move(ranges));
  return vol;
}

}  // namespace vobj::io
