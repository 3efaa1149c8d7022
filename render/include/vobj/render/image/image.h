#pragma once
#include <cstddef>
#include <vector>

#include <glm/glm.hpp>

namespace vobj::render {

// Index of pixel (x, y) in an image `width` pixels wide stored row by row, row 0 at the top.
inline std::size_t pixelIndex(int x, int y, int width) {
  return std::size_t(y) * std::size_t(width) + std::size_t(x);
}

// Premultiplied float RGBA, row 0 at the top, pixel (x, y) at pixelIndex(x, y, width).
struct Image {
  int width = 0;
  int height = 0;
  std::vector<glm::vec4> pixels;

  Image() = default;
  Image(int w, int h) : width(w), height(h), pixels(std::size_t(w) * std::size_t(h), glm::vec4(0.0f)) {}
  glm::vec4& at(int x, int y) { return pixels[pixelIndex(x, y, width)]; }
  const glm::vec4& at(int x, int y) const { return pixels[pixelIndex(x, y, width)]; }
};

}  // namespace vobj::render
