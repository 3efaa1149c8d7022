#include "jpeg2000.h"

#include <algorithm>
#include <cstring>
#include <memory>

// By its versioned path: ITK's include directories hold the old, renamed OpenJPEG ITK bundles.
#include <openjpeg-2.5/openjpeg.h>

namespace vobj::io::detail {

namespace {

// The bytes OpenJPEG reads, as its stream callbacks see them.
struct Memory {
  const std::uint8_t* bytes;
  std::size_t size, pos = 0;
};

OPJ_SIZE_T readMemory(void* out, OPJ_SIZE_T n, void* user) {
  auto* m = static_cast<Memory*>(user);
  if (m->pos >= m->size) return static_cast<OPJ_SIZE_T>(-1);  // end of stream
  const std::size_t k = std::min<std::size_t>(n, m->size - m->pos);
  std::memcpy(out, m->bytes + m->pos, k);
  m->pos += k;
  return k;
}

OPJ_OFF_T skipMemory(OPJ_OFF_T n, void* user) {
  auto* m = static_cast<Memory*>(user);
  if (n < 0) {
    if (static_cast<std::size_t>(-n) > m->pos) return -1;
    m->pos -= static_cast<std::size_t>(-n);
    return n;
  }
  const std::size_t k = std::min<std::size_t>(static_cast<std::size_t>(n), m->size - m->pos);
  m->pos += k;
  return k == 0 && n > 0 ? -1 : static_cast<OPJ_OFF_T>(k);
}

OPJ_BOOL seekMemory(OPJ_OFF_T to, void* user) {
  auto* m = static_cast<Memory*>(user);
  if (to < 0 || static_cast<std::size_t>(to) > m->size) return OPJ_FALSE;
  m->pos = static_cast<std::size_t>(to);
  return OPJ_TRUE;
}

// OpenJPEG's first error message, its warnings and information dropped.
void keepError(const char* msg, void* user) {
  auto* why = static_cast<std::string*>(user);
  if (why->empty() && msg) {
    *why = msg;
    while (!why->empty() && (why->back() == '\n' || why->back() == ' ')) why->pop_back();
  }
}
void dropMessage(const char*, void*) {}

struct CodecDeleter {
  void operator()(opj_codec_t* c) const { opj_destroy_codec(c); }
};
struct StreamDeleter {
  void operator()(opj_stream_t* s) const { opj_stream_destroy(s); }
};
struct ImageDeleter {
  void operator()(opj_image_t* i) const { opj_image_destroy(i); }
};

// One decoding: the codec, its stream over the bytes and the image it reads.
struct Session {
  Memory memory;
  std::string error;
  std::unique_ptr<opj_codec_t, CodecDeleter> codec;
  std::unique_ptr<opj_stream_t, StreamDeleter> stream;
  std::unique_ptr<opj_image_t, ImageDeleter> image;
};

constexpr std::uint8_t kJp2Signature[12] = {0x00, 0x00, 0x00, 0x0C, 0x6A, 0x50, 0x20, 0x20, 0x0D, 0x0A, 0x87, 0x0A};

// Opens the stream and reads the main header into s.image; false with s.error on failure.
bool openAndReadHeader(Session& s, const std::uint8_t* bytes, std::size_t n) {
  // Fragments have even lengths: zero bytes after the end-of-codestream marker (EOC) are padding.
  std::size_t end = n;
  while (end > 0 && bytes[end - 1] == 0x00) --end;
  if (end >= 2 && bytes[end - 2] == 0xFF && bytes[end - 1] == 0xD9) n = end;
  OPJ_CODEC_FORMAT format;
  if (n >= sizeof kJp2Signature && std::memcmp(bytes, kJp2Signature, sizeof kJp2Signature) == 0) {
    format = OPJ_CODEC_JP2;
  } else if (n >= 4 && bytes[0] == 0xFF && bytes[1] == 0x4F && bytes[2] == 0xFF && bytes[3] == 0x51) {
    format = OPJ_CODEC_J2K;
  } else {
    s.error = "neither a JPEG 2000 codestream (SOC then SIZ) nor a JP2 file";
    return false;
  }
  s.memory = Memory{bytes, n};
  s.codec.reset(opj_create_decompress(format));
  if (!s.codec) {
    s.error = "OpenJPEG could not create a decoder";
    return false;
  }
  opj_set_error_handler(s.codec.get(), keepError, &s.error);
  opj_set_warning_handler(s.codec.get(), dropMessage, nullptr);
  opj_set_info_handler(s.codec.get(), dropMessage, nullptr);
  opj_dparameters_t params;
  opj_set_default_decoder_parameters(&params);
  if (!opj_setup_decoder(s.codec.get(), &params)) {
    if (s.error.empty()) s.error = "OpenJPEG rejected the decoder parameters";
    return false;
  }
  s.stream.reset(opj_stream_create(OPJ_J2K_STREAM_CHUNK_SIZE, OPJ_TRUE));
  if (!s.stream) {
    s.error = "OpenJPEG could not create a stream";
    return false;
  }
  opj_stream_set_user_data(s.stream.get(), &s.memory, nullptr);
  opj_stream_set_user_data_length(s.stream.get(), n);
  opj_stream_set_read_function(s.stream.get(), readMemory);
  opj_stream_set_skip_function(s.stream.get(), skipMemory);
  opj_stream_set_seek_function(s.stream.get(), seekMemory);
  opj_image_t* image = nullptr;
  const bool ok = opj_read_header(s.stream.get(), s.codec.get(), &image);
  s.image.reset(image);
  if (!ok || !image || image->numcomps == 0 || !image->comps) {
    if (s.error.empty()) s.error = "unreadable main header";
    return false;
  }
  return true;
}

J2kInfo infoOf(const opj_image_t& image) {
  J2kInfo info;
  const opj_image_comp_t& c = image.comps[0];
  info.width = c.w ? c.w : image.x1 - image.x0;
  info.height = c.h ? c.h : image.y1 - image.y0;
  info.components = image.numcomps;
  info.precision = c.prec;
  info.isSigned = c.sgnd != 0;
  return info;
}

}  // namespace

std::optional<J2kInfo> readJ2kHeader(const std::uint8_t* bytes, std::size_t n, std::string& why) {
  Session s;
  if (!openAndReadHeader(s, bytes, n)) {
    why = s.error;
    return std::nullopt;
  }
  return infoOf(*s.image);
}

std::optional<J2kImage> decodeJ2k(const std::uint8_t* bytes, std::size_t n, std::string& why) {
  Session s;
  if (!openAndReadHeader(s, bytes, n)) {
    why = s.error;
    return std::nullopt;
  }
  if (!opj_decode(s.codec.get(), s.stream.get(), s.image.get()) || !opj_end_decompress(s.codec.get(), s.stream.get())) {
    why = s.error.empty() ? "the codestream does not decode" : s.error;
    return std::nullopt;
  }
  const opj_image_t& image = *s.image;
  J2kImage out;
  out.info = infoOf(image);
  for (OPJ_UINT32 k = 0; k < image.numcomps; ++k) {
    const opj_image_comp_t& c = image.comps[k];
    if (c.dx != 1 || c.dy != 1 || c.w != out.info.width || c.h != out.info.height || c.factor != 0) {
      why = "component " + std::to_string(k) + " is subsampled or of another size than the first";
      return std::nullopt;
    }
    if (c.prec == 0 || c.prec > 31 || !c.data) {
      why = "component " + std::to_string(k) + " has " + std::to_string(c.prec) + "-bit samples or no data";
      return std::nullopt;
    }
    const std::size_t count = std::size_t(c.w) * std::size_t(c.h);
    out.planes.emplace_back(c.data, c.data + count);
  }
  return out;
}

}  // namespace vobj::io::detail
