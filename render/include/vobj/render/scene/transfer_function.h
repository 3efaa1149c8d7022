#pragma once
// Transfer functions: a piecewise-linear map from physical value to colour and opacity, and its
// baked form (TransferTable) that every renderer samples, so that all renderers classify
// identically and empty-space skipping is conservative with respect to what is sampled.
#include <vector>

#include <glm/glm.hpp>

namespace vobj::render {

// Where a value falls in a table of n >= 2 evenly spaced entries, the first at value lo and
// 1 / scale apart: the entry below it (at most n - 2, so that the next one exists) and the
// fraction of the way to the next. NaN and values below lo go to entry 0, values past the last
// entry to the last one. TransferTable::lookup and PreIntegrationTable::coordinate both take it;
// the packet kernels repeat these float operations in this order, so the images stay the same
// bit for bit: keep them.
struct TableCell {
  int index = 0;
  float fraction = 0.0f;
};
inline TableCell tableCell(float value, float lo, float scale, int n) {
  float x = (value - lo) * scale;
  x = x > 0.0f ? x : 0.0f;  // also maps NaN to entry 0
  const float last = float(n - 1);
  x = x < last ? x : last;
  int i = int(x);
  i = i < n - 2 ? i : n - 2;
  return {i, x - float(i)};
}

struct TransferPoint {
  float value = 0.0f;
  glm::vec3 rgb{1.0f};
  // Opacity of a layer one opacity unit thick (RenderSettings::opacityUnitMm): a slab of constant
  // alpha a and thickness L transmits (1 - a)^(L / unit), whatever the step.
  float alpha = 0.0f;
};

// Points sorted by value; outside [first, last] the end points' colour and opacity hold.
// An empty function is fully transparent.
class TransferFunction {
 public:
  TransferFunction() = default;
  explicit TransferFunction(std::vector<TransferPoint> points);  // sorts; throws ArgumentError on NaN or alpha outside [0,1]
  const std::vector<TransferPoint>& points() const { return points_; }
  bool empty() const { return points_.empty(); }
  glm::vec4 evaluate(float value) const;  // exact piecewise-linear rgb, alpha (uncorrected)
  bool fullyTransparent() const;          // alpha is 0 everywhere

 private:
  std::vector<TransferPoint> points_;
};

// A TransferFunction baked for one step: entries spanning [lo, hi] (its first and last point),
// each holding rgb and the step-corrected opacity 1 - (1 - alpha)^(stepMm / opacityUnitMm).
// Lookups interpolate linearly between entries; values outside [lo, hi] clamp. maxAlpha() is
// conservative for that interpolation: it is the largest corrected opacity lookup() can return for
// any value in range.
//
// Size: by default the table is sized by the function, so that a narrow feature keeps its shape
// however far the other points lie: the narrowest segment spans at least 8 entries, and when
// every point lies on a common grid (integer HU, tenths of an SUV: what people type) the entries
// refine that grid, so every point falls on an entry and rgb between entries is the function
// itself. Never fewer than minSize, never more than maxSize entries (a function whose narrowest
// segment is below span / maxSize gets fewer entries per segment). Between entries the corrected
// opacity is interpolated linearly: that, not the breakpoints, is the table's remaining error.
// An explicit size gives exactly that many evenly spaced entries.
class TransferTable {
 public:
  static constexpr int minSize = 4096;
  static constexpr int maxSize = 1 << 18;
  static constexpr int sizedByFunction = 0;
  TransferTable() = default;
  TransferTable(const TransferFunction& tf, double stepMm, double opacityUnitMm, int size = sizedByFunction);
  // The entries a table of `tf` gets by default (see above).
  static int sizeFor(const TransferFunction& tf);

  glm::vec4 lookup(float value) const {
    if (size_ == 0) return glm::vec4(0.0f);
    const TableCell c = tableCell(value, lo_, scale_, size_);
    const glm::vec4& a = entries_[c.index];
    const glm::vec4& b = entries_[c.index + 1];
    return a + (b - a) * c.fraction;
  }
  // Largest corrected alpha lookup() returns for a value in [lo, hi] (lo <= hi).
  float maxAlpha(float lo, float hi) const;
  bool fullyTransparent() const { return transparent_; }
  float domainLo() const { return lo_; }
  float domainHi() const { return hi_; }
  int size() const { return size_; }
  // The baked entries and the value-to-entry scale lookup() uses (SIMD kernels repeat lookup()).
  const glm::vec4* entries() const { return entries_.data(); }
  float scale() const { return scale_; }

 private:
  int entryIndex(float value) const;  // floor of the table coordinate, clamped to [0, size-1]
  std::vector<glm::vec4> entries_;
  float lo_ = 0.0f, hi_ = 0.0f, scale_ = 0.0f;
  int size_ = 0;
  bool transparent_ = true;
};

}  // namespace vobj::render
