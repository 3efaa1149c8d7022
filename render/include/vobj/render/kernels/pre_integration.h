#pragma once
// Pre-integrated transfer functions (Engel, Kraus, Ertl 2001; RenderSettings::preIntegration).
// Post-classification takes the transfer function at one value per step: a feature narrower in
// value than the values one step crosses (a 40 HU bone edge crossed in a fraction of a voxel) is
// hit or missed depending on where the samples fall. Pre-integration assumes the value runs
// linearly between a step's front and back value and takes the emission-absorption integral of
// the transfer function along that ramp from a table indexed by the two values, so every feature
// the ramp crosses contributes whatever the step.
//
// The table of one transfer function, one step and one opacity unit: for front value sf and back
// value sb, a slab of length step whose value runs linearly from sf to sb, with the renderers'
// optical model (transfer_function.h: alpha a over the opacity unit u is the extinction
// sigma = -ln(1 - a) / u, alpha 1 capped at 1 - 2^-50 as the ground truth does; emission is the
// colour times the extinction), integrated front to back:
//   alpha(sf, sb) = 1 - exp(-(step / (sb - sf)) * (T(sb) - T(sf)))       T(s) = integral of sigma
//   C(sf, sb)     = the premultiplied colour of the slab, its pieces composited front to back.
// At sf == sb both are the post-classified step's: alpha = 1 - (1 - a)^(step / u), C = rgb * alpha.
//
// Layout. Both axes span the same values [lo, hi]: the transfer function's points and the
// object's data range together, so no value a sample can take is clamped (a ramp from 100 to
// 1000 HU through a function whose points are 180 and 220 is integrated as such). The axis is
// warped: of its size - 1 cells a quarter are spread evenly over [lo, hi] and three quarters
// over the function's segments where it changes (equally per segment, each spreading its share
// with density 1 / (w + d) at distance d from the segment, w its width), so a narrow feature gets
// as many cells as a wide one and the slabs that reach it from far away keep their precision. A
// value goes to its axis coordinate through a dense table of axisSize values (linear
// interpolation), and the entry is interpolated bilinearly from the four around it; the entries
// sit at the values that invert that dense table exactly.
//
// Building: prefix integrals of sigma and colour * sigma on 32768 cells over [lo, hi] (3-point
// Gauss-Legendre per piece, split at the function's points), then each entry as `pieces` equal
// sub-slabs, each integrated from the prefix integrals without its own attenuation and composited
// front to back (the running-integral method; exact in alpha, in colour exact but for the order
// of colours inside a sub-slab), in parallel over the rows.
#include <cstdint>
#include <memory>
#include <vector>

#include <glm/glm.hpp>

#include "vobj/render/scene/transfer_function.h"

namespace vobj::render {

class PreIntegrationTable {
 public:
  // Entries per axis (size x size entries of 4 floats): 256 by the measurements of
  // docs/accuracy.md ("Pre-integration table"), where 512 changes no RMSE in the first three digits.
  static constexpr int defaultSize = 256;
  static constexpr int axisSize = 16384;
  static constexpr int pieces = 16;

  PreIntegrationTable() = default;
  // [dataLo, dataHi]: the physical values the object's reconstruction can take (ignored when not
  // finite). Throws ArgumentError for a step or opacity unit that is not positive and finite.
  PreIntegrationTable(const TransferFunction& tf, double dataLo, double dataHi, double stepMm,
                      double opacityUnitMm, int size = defaultSize);

  bool empty() const { return size_ == 0; }
  int size() const { return size_; }
  float domainLo() const { return lo_; }
  float domainHi() const { return hi_; }
  // Everything the table keeps: entries, axis, entry values and the prefix integrals integrate() uses.
  std::size_t bytes() const {
    return entries_.size() * sizeof(glm::vec4) + (axis_.size() + values_.size()) * sizeof(float) +
           prefix_.size() * sizeof(glm::dvec4);
  }

  // Axis coordinate of value v in [0, size - 1] (NaN to 0, values outside [lo, hi] clamped).
  float coordinate(float v) const {
    const TableCell c = tableCell(v, lo_, axisScale_, axisSize);
    const std::size_t m = std::size_t(c.index);
    return axis_[m] + (axis_[m + 1] - axis_[m]) * c.fraction;
  }
  // Premultiplied colour and opacity of the slab from front value sf to back value sb.
  glm::vec4 premultiplied(float sf, float sb) const {
    if (size_ == 0) return glm::vec4(0.0f);
    const float uf = coordinate(sf), ub = coordinate(sb);
    int i = int(uf), j = int(ub);
    i = i < size_ - 2 ? i : size_ - 2;
    j = j < size_ - 2 ? j : size_ - 2;
    const float fx = uf - float(i), fy = ub - float(j);
    const glm::vec4* r0 = entries_.data() + std::size_t(i) + std::size_t(size_) * std::size_t(j);
    const glm::vec4* r1 = r0 + size_;
    const glm::vec4 a = r0[0] + (r0[1] - r0[0]) * fx;
    const glm::vec4 b = r1[0] + (r1[1] - r1[0]) * fx;
    return a + (b - a) * fy;
  }
  // The slab's colour (not premultiplied: what shading takes, as a post-classified sample's
  // transfer-function colour) and opacity.
  glm::vec4 lookup(float sf, float sb) const {
    const glm::vec4 c = premultiplied(sf, sb);
    if (!(c.a > 0.0f)) return glm::vec4(0.0f);
    return glm::vec4(glm::vec3(c) / c.a, c.a);
  }

  // Widens [lo, hi] to every value whose entries a lookup of front and back values in [lo, hi]
  // interpolates (and a prefix cell more), so that a range test of the transfer function over the
  // widened range is conservative for this table (visibility.h). NaN bounds stay NaN.
  void widen(float& lo, float& hi) const;

  // The slab integral the entries sample, without the table: premultiplied colour and opacity
  // from `subSlabs` sub-slabs (values clamped to [lo, hi]; tests and the choice of size).
  glm::dvec4 integrate(double sf, double sb, int subSlabs = pieces) const;

  // The table of these inputs, built once and shared (a process-wide cache of the most recent
  // tables, keyed on every input): objects and frames with the same classification reuse it.
  static std::shared_ptr<const PreIntegrationTable> shared(const TransferFunction& tf, double dataLo, double dataHi,
                                                           double stepMm, double opacityUnitMm,
                                                           int size = defaultSize);

 private:
  std::vector<glm::vec4> entries_;
  std::vector<float> axis_;
  std::vector<float> values_;  // the value of each entry index
  // Prefix integrals (rgb: colour * sigma, a: sigma) at the prefix grid's nodes over [lo, hi].
  std::vector<glm::dvec4> prefix_;
  double step_ = 1.0, prefixScale_ = 0.0;
  float lo_ = 0.0f, hi_ = 0.0f, axisScale_ = 0.0f;
  int size_ = 0;
  glm::dvec4 prefixAt(double v) const;
};

}  // namespace vobj::render
