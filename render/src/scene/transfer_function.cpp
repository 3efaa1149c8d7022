#include "vobj/render/scene/transfer_function.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "vobj/core/error.h"

namespace vobj::render {

TransferFunction::TransferFunction(std::vector<TransferPoint> points) : points_(std::move(points)) {
  for (const auto& p : points_) {
    if (!std::isfinite(p.value) || !std::isfinite(p.alpha) || !std::isfinite(p.rgb.r) ||
        !std::isfinite(p.rgb.g) || !std::isfinite(p.rgb.b))
      throw ArgumentError("transfer function point is not finite");
    if (p.alpha < 0.0f || p.alpha > 1.0f) throw ArgumentError("transfer function alpha outside [0, 1]");
  }
  std::stable_sort(points_.begin(), points_.end(),
                   [](const TransferPoint& a, const TransferPoint& b) { return a.value < b.value; });
}

glm::vec4 TransferFunction::evaluate(float v) const {
  if (points_.empty()) return glm::vec4(0.0f);
  if (!(v > points_.front().value)) return glm::vec4(points_.front().rgb, points_.front().alpha);
  if (!(v < points_.back().value)) return glm::vec4(points_.back().rgb, points_.back().alpha);
  const auto it = std::upper_bound(points_.begin(), points_.end(), v,
                                   [](float x, const TransferPoint& p) { return x < p.value; });
  const TransferPoint& b = *it;
  const TransferPoint& a = *(it - 1);
  const float span = b.value - a.value;
  const float f = span > 0.0f ? (v - a.value) / span : 1.0f;
  return glm::mix(glm::vec4(a.rgb, a.alpha), glm::vec4(b.rgb, b.alpha), f);
}

bool TransferFunction::fullyTransparent() const {
  return std::all_of(points_.begin(), points_.end(), [](const TransferPoint& p) { return p.alpha <= 0.0f; });
}

namespace {
// The largest h among the grids people write on (decimal steps, their halves, quarters, fifths,
// and the narrowest segment cut in k <= 64 parts) such that every point lies on lo + k h (within
// 1e-3 h, which float points' rounding stays under); 0 when none has at most maxCells cells.
double commonGrid(const std::vector<TransferPoint>& pts, double span, double narrowest, double maxCells) {
  const double lo = pts.front().value;
  const auto onGrid = [&](double h) {
    if (!(h > 0.0) || h > span * (1.0 + 1e-9) || span / h > maxCells + 0.5) return false;
    for (const TransferPoint& p : pts) {
      const double x = (double(p.value) - lo) / h;
      if (std::abs(x - std::round(x)) > 1e-3) return false;
    }
    return true;
  };
  double best = 0.0;
  for (int k = 1; k <= 64; ++k)
    if (narrowest / k > best && onGrid(narrowest / k)) best = narrowest / k;
  for (double decade = 1e3; decade >= 1e-4; decade /= 10.0)
    for (const double m : {5.0, 2.5, 2.0, 1.0, 0.5, 0.25, 0.2})
      if (m * decade > best && onGrid(m * decade)) best = m * decade;
  return best > 0.0 ? span / std::round(span / best) : 0.0;  // the last point exactly on it
}
}  // namespace

int TransferTable::sizeFor(const TransferFunction& tf) {
  const auto& pts = tf.points();
  if (pts.size() < 2) return minSize;
  const double span = double(pts.back().value) - double(pts.front().value);
  double narrowest = std::numeric_limits<double>::infinity();
  for (std::size_t i = 1; i < pts.size(); ++i) {
    const double d = double(pts[i].value) - double(pts[i - 1].value);
    if (d > 0.0) narrowest = std::min(narrowest, d);
  }
  if (!(span > 0.0) || !std::isfinite(narrowest)) return minSize;
  const double maxCells = double(maxSize - 1);
  // Cells wanted: the narrowest segment over at least 8, the table at least minSize entries.
  const double want = std::max(double(minSize - 1), std::ceil(8.0 * span / narrowest));
  if (const double h = commonGrid(pts, span, narrowest, maxCells); h > 0.0) {
    // Refine the points' grid evenly: every point stays on an entry.
    const double cells = std::round(span / h);
    double refine = std::ceil(want / cells);
    if (cells * refine > maxCells) refine = std::floor(maxCells / cells);
    return int(cells * refine) + 1;
  }
  return int(std::min(want, maxCells)) + 1;
}

TransferTable::TransferTable(const TransferFunction& tf, double stepMm, double opacityUnitMm, int size) {
  if (!(stepMm > 0.0) || !(opacityUnitMm > 0.0) || !std::isfinite(stepMm) || !std::isfinite(opacityUnitMm))
    throw ArgumentError("step and opacity unit must be positive and finite");
  if (tf.empty()) return;
  size_ = size == sizedByFunction ? sizeFor(tf) : std::max(size, 2);
  lo_ = tf.points().front().value;
  hi_ = tf.points().back().value;
  if (!(hi_ > lo_)) hi_ = lo_ + 1.0f;  // a single point: constant function
  scale_ = float(size_ - 1) / (hi_ - lo_);
  entries_.resize(std::size_t(size_));
  const double ratio = stepMm / opacityUnitMm;
  transparent_ = true;
  for (int i = 0; i < size_; ++i) {
    const float v = float(double(lo_) + (double(hi_) - double(lo_)) * double(i) / double(size_ - 1));
    glm::vec4 e = tf.evaluate(v);
    const double a = std::clamp(double(e.a), 0.0, 1.0);
    e.a = a >= 1.0 ? 1.0f : float(-std::expm1(ratio * std::log1p(-a)));
    if (e.a > 0.0f) transparent_ = false;
    entries_[std::size_t(i)] = e;
  }
}

int TransferTable::entryIndex(float value) const {
  float x = (value - lo_) * scale_;
  x = std::clamp(x, 0.0f, float(size_ - 1));
  return int(x);
}

float TransferTable::maxAlpha(float lo, float hi) const {
  if (size_ == 0 || transparent_) return 0.0f;
  if (std::isnan(lo) || std::isnan(hi)) return 1.0f;  // unknown range: assume visible
  const int a = entryIndex(lo);
  const int b = std::min(entryIndex(hi) + 1, size_ - 1);  // interpolation reaches the next entry
  float m = 0.0f;
  for (int i = a; i <= b; ++i) m = std::max(m, entries_[std::size_t(i)].a);
  return m;
}

}  // namespace vobj::render
