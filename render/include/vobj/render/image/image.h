#pragma once
#include <vector>

#include <glm/glm.hpp>

namespace vobj::render {

// Premultiplied float RGBA, row 0 at the top, pixel (x, y) at index y * width + x.
struct Image {
  int width = 0;
  int height = 0;
  std::vector<glm::vec4> pixels;

  Image() = default;
  Image(int w, int h) : width(w), height(h), pixels(std::size_t(w) * std::size_t(h), glm::vec4(0.0f)) {}
  glm::vec4& at(int x, int y) { return pixels[std::size_t(y) * std::size_t(width) + std::size_t(x)]; }
  const glm::vec4& at(int x, int y) const { return pixels[std::size_t(y) * std::size_t(width) + std::size_t(x)]; }
};

}  // namespace vobj::render
