#include "vobj/render/image/image_io.h"

#include <png.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>
#include <fstream>
#include <sstream>
#include <string>

#include "vobj/core/atomic_file.h"
#include "vobj/core/error.h"

namespace vobj::render {

static_assert(std::endian::native == std::endian::little, "npy I/O assumes a little-endian host");

namespace {
std::uint8_t to8(float x) {
  if (!std::isfinite(x)) x = 0.0f;
  return std::uint8_t(std::lround(255.0f * std::clamp(x, 0.0f, 1.0f)));
}
[[noreturn]] void ioFail(const std::filesystem::path& p, const std::string& msg) {
  throw IoError(msg, ErrorContext{p.string(), "", ""});
}
}  // namespace

Rgba8Image toRgba8(const Image& img, const glm::vec4& bg) {
  Rgba8Image out;
  out.width = img.width;
  out.height = img.height;
  out.rgba.resize(std::size_t(img.width) * std::size_t(img.height) * 4);
  const glm::vec3 bgPremult = glm::vec3(bg) * bg.a;
  for (std::size_t i = 0; i < img.pixels.size(); ++i) {
    glm::vec4 p = img.pixels[i];
    for (int c = 0; c < 4; ++c)
      if (!std::isfinite(p[c])) p[c] = 0.0f;
    const float t = 1.0f - std::clamp(p.a, 0.0f, 1.0f);
    const glm::vec3 c = glm::vec3(p) + t * bgPremult;
    const float a = p.a + t * bg.a;
    const glm::vec3 straight = a > 0.0f ? c / a : glm::vec3(0.0f);
    out.rgba[i * 4 + 0] = to8(straight.r);
    out.rgba[i * 4 + 1] = to8(straight.g);
    out.rgba[i * 4 + 2] = to8(straight.b);
    out.rgba[i * 4 + 3] = to8(a);
  }
  return out;
}

void writePng(const std::filesystem::path& path, const Rgba8Image& image) {
  if (image.width <= 0 || image.height <= 0 ||
      image.rgba.size() != std::size_t(image.width) * image.height * 4)
    throw ArgumentError("writePng: image has no pixels or a wrong buffer size");
  png_image p;
  std::memset(&p, 0, sizeof p);
  p.version = PNG_IMAGE_VERSION;
  p.width = png_uint_32(image.width);
  p.height = png_uint_32(image.height);
  p.format = PNG_FORMAT_RGBA;
  writeFileAtomically(path, [&](const std::filesystem::path& tmp) {
    if (!png_image_write_to_file(&p, tmp.c_str(), 0, image.rgba.data(), 0, nullptr)) {
      const std::string msg = p.message;
      png_image_free(&p);
      ioFail(path, "cannot write PNG: " + msg);
    }
  });
}

Rgba8Image readPng(const std::filesystem::path& path) {
  png_image p;
  std::memset(&p, 0, sizeof p);
  p.version = PNG_IMAGE_VERSION;
  if (!png_image_begin_read_from_file(&p, path.string().c_str()))
    ioFail(path, std::string("cannot read PNG: ") + p.message);
  p.format = PNG_FORMAT_RGBA;
  Rgba8Image out;
  out.width = int(p.width);
  out.height = int(p.height);
  out.rgba.resize(PNG_IMAGE_SIZE(p));
  if (!png_image_finish_read(&p, nullptr, out.rgba.data(), 0, nullptr)) {
    const std::string msg = p.message;
    png_image_free(&p);
    ioFail(path, "cannot decode PNG: " + msg);
  }
  return out;
}

void writeNpy(const std::filesystem::path& path, const Image& image) {
  std::string header = "{'descr': '<f4', 'fortran_order': False, 'shape': (" + std::to_string(image.height) +
                       ", " + std::to_string(image.width) + ", 4), }";
  const std::size_t total = 10 + header.size() + 1;  // magic(6) + version(2) + len(2) + header + '\n'
  header.append((64 - total % 64) % 64, ' ');
  header += '\n';
  std::string bytes = {'\x93', 'N', 'U', 'M', 'P', 'Y', 1, 0};
  const std::uint16_t len = std::uint16_t(header.size());
  bytes.append(reinterpret_cast<const char*>(&len), 2);
  bytes += header;
  bytes.append(reinterpret_cast<const char*>(image.pixels.data()), image.pixels.size() * sizeof(glm::vec4));
  writeFileAtomically(path, bytes);
}

Image readNpy(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) ioFail(path, "cannot open npy file");
  char magic[8];
  in.read(magic, 8);
  if (!in || std::memcmp(magic, "\x93NUMPY", 6) != 0) ioFail(path, "not a npy file");
  std::size_t len = 0;
  if (magic[6] == 1) {
    std::uint16_t l;
    in.read(reinterpret_cast<char*>(&l), 2);
    len = l;
  } else if (magic[6] == 2 || magic[6] == 3) {
    std::uint32_t l;
    in.read(reinterpret_cast<char*>(&l), 4);
    len = l;
  } else {
    ioFail(path, "unsupported npy version " + std::to_string(int(magic[6])));
  }
  std::string header(len, '\0');
  in.read(header.data(), std::streamsize(len));
  if (!in) ioFail(path, "truncated npy header");
  std::string compact;
  for (char c : header)
    if (c != ' ' && c != '\n') compact += c;
  if (compact.find("'descr':'<f4'") == std::string::npos)
    ioFail(path, "npy array is not little-endian float32");
  if (compact.find("'fortran_order':False") == std::string::npos)
    ioFail(path, "npy array is in Fortran order");
  const auto s = compact.find("'shape':(");
  if (s == std::string::npos) ioFail(path, "npy header has no shape");
  int h = 0, w = 0, c = 0;
  if (std::sscanf(compact.c_str() + s + 9, "%d,%d,%d", &h, &w, &c) != 3 || c != 4 || h <= 0 || w <= 0)
    ioFail(path, "npy array is not of shape (H, W, 4)");
  Image img(w, h);
  in.read(reinterpret_cast<char*>(img.pixels.data()), std::streamsize(img.pixels.size() * sizeof(glm::vec4)));
  if (!in) ioFail(path, "truncated npy data");
  return img;
}

ImageDifference compareImages(const Rgba8Image& a, const Rgba8Image& b) {
  if (a.width != b.width || a.height != b.height)
    throw ArgumentError("image sizes differ: " + std::to_string(a.width) + "x" + std::to_string(a.height) +
                        " vs " + std::to_string(b.width) + "x" + std::to_string(b.height));
  ImageDifference d;
  double sum = 0.0;
  for (std::size_t i = 0; i < a.rgba.size(); i += 4) {
    bool differs = false;
    for (int c = 0; c < 4; ++c) {
      const int x = std::abs(int(a.rgba[i + c]) - int(b.rgba[i + c]));
      sum += double(x) * x;
      d.maxAbs = std::max(d.maxAbs, x);
      differs = differs || x != 0;
    }
    d.pixelsDiffering += differs;
  }
  d.rmse = a.rgba.empty() ? 0.0 : std::sqrt(sum / double(a.rgba.size()));
  return d;
}

Rgba8Image differenceImage(const Rgba8Image& a, const Rgba8Image& b, float gain) {
  compareImages(a, b);  // size check
  Rgba8Image d = a;
  for (std::size_t i = 0; i < a.rgba.size(); i += 4) {
    for (int c = 0; c < 3; ++c) {
      const float x = gain * float(std::abs(int(a.rgba[i + c]) - int(b.rgba[i + c])));
      d.rgba[i + c] = std::uint8_t(std::min(255.0f, x));
    }
    const float da = gain * float(std::abs(int(a.rgba[i + 3]) - int(b.rgba[i + 3])));
    d.rgba[i] = std::max(d.rgba[i], std::uint8_t(std::min(255.0f, da)));  // alpha differences show in red
    d.rgba[i + 3] = 255;
  }
  return d;
}

}  // namespace vobj::render
