#pragma once
// Image files: 8-bit PNG for people, float32 .npy for measurements.
//
// PNG: the premultiplied render is composited over the scene background (straight RGBA `bg`):
//   C = premult.rgb + (1 - premult.a) * bg.rgb * bg.a        (premultiplied result)
//   A = premult.a   + (1 - premult.a) * bg.a
// and stored as straight (non-premultiplied) 8-bit RGBA, as PNG requires: rgb = C / A when A > 0,
// else 0; each channel round(255 * clamp(x, 0, 1)); non-finite values count as 0. With an opaque
// background (the default) A = 1 and the PNG rgb is C itself.
//
// NPY: NumPy format v1.0, little-endian float32 ('<f4'), C order, shape (height, width, 4), the
// premultiplied RGBA exactly as rendered (row 0 at the top), not composited.
#include <cstdint>
#include <filesystem>
#include <vector>

#include <glm/glm.hpp>

#include "vobj/render/image/image.h"

namespace vobj::render {

// Straight 8-bit RGBA, row 0 at the top, 4 bytes per pixel.
struct Rgba8Image {
  int width = 0;
  int height = 0;
  std::vector<std::uint8_t> rgba;
  const std::uint8_t* at(int x, int y) const { return &rgba[pixelIndex(x, y, width) * 4]; }
};

Rgba8Image toRgba8(const Image& premultiplied, const glm::vec4& background);

// Throws IoError naming the path when the file cannot be written or read or is not a PNG / npy of
// the expected layout.
void writePng(const std::filesystem::path& path, const Rgba8Image& image);
Rgba8Image readPng(const std::filesystem::path& path);  // any PNG, converted to straight RGBA8
void writeNpy(const std::filesystem::path& path, const Image& image);
Image readNpy(const std::filesystem::path& path);  // '<f4' arrays of shape (H, W, 4)

// Differences of two 8-bit images of the same size, over all four channels, in 8-bit units.
struct ImageDifference {
  double rmse = 0.0;  // sqrt(mean((a - b)^2)) over all channels of all pixels
  int maxAbs = 0;     // largest channel difference
  std::size_t pixelsDiffering = 0;
};
// Throws ArgumentError when the sizes differ.
ImageDifference compareImages(const Rgba8Image& a, const Rgba8Image& b);
// |a - b| per channel, scaled by `gain` and clamped, alpha forced to 255 so differences show.
Rgba8Image differenceImage(const Rgba8Image& a, const Rgba8Image& b, float gain = 4.0f);

}  // namespace vobj::render
