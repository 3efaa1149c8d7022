#include "vobj/render/kernels/pre_integration.h"

#include <algorithm>
#include <cmath>
#include <list>
#include <map>
#include <mutex>

#include "vobj/core/error.h"
#include "vobj/core/parallel.h"

namespace vobj::render {

namespace {

constexpr int kPrefixCells = 32768;

// The transfer function in double: piecewise linear between its points, constant outside.
struct DoubleFunction {
  std::vector<double> v;
  std::vector<glm::dvec4> c;  // rgb, alpha
  explicit DoubleFunction(const TransferFunction& tf) {
    for (const TransferPoint& p : tf.points()) {
      v.push_back(p.value);
      c.emplace_back(glm::dvec3(p.rgb), double(p.alpha));
    }
  }
  glm::dvec4 operator()(double x) const {
    if (!(x > v.front())) return c.front();
    if (!(x < v.back())) return c.back();
    const std::size_t i = std::size_t(std::upper_bound(v.begin(), v.end(), x) - v.begin());
    const double span = v[i] - v[i - 1];
    const double f = span > 0.0 ? (x - v[i - 1]) / span : 1.0;
    return c[i - 1] + (c[i] - c[i - 1]) * f;
  }
};

// (colour * sigma, sigma) of an opacity over the opacity unit; alpha 1 as the ground truth caps it.
glm::dvec4 emissionExtinction(const glm::dvec4& c, double unitMm) {
  const double a = std::clamp(c.a, 0.0, 1.0 - std::ldexp(1.0, -50));
  const double sigma = -std::log1p(-a) / unitMm;
  return glm::dvec4(glm::dvec3(c) * sigma, sigma);
}

}  // namespace

PreIntegrationTable::PreIntegrationTable(const TransferFunction& tf, double dataLo, double dataHi, double stepMm,
                                         double opacityUnitMm, int size) {
  if (!(stepMm > 0.0) || !(opacityUnitMm > 0.0) || !std::isfinite(stepMm) || !std::isfinite(opacityUnitMm))
    throw ArgumentError("step and opacity unit must be positive and finite");
  if (tf.empty()) return;
  const DoubleFunction fn(tf);
  double lo = fn.v.front(), hi = fn.v.back();
  if (std::isfinite(dataLo)) lo = std::min(lo, dataLo);
  if (std::isfinite(dataHi)) hi = std::max(hi, dataHi);
  lo_ = float(lo);
  hi_ = float(hi);
  if (!(hi_ > lo_)) hi_ = lo_ + std::max(1.0f, std::fabs(lo_) * 1e-6f);  // one value: a constant function
  lo = lo_;
  hi = hi_;
  size_ = std::max(size, 4);
  step_ = stepMm;

  // Prefix integrals of (colour * sigma, sigma), each cell split at the function's points.
  prefix_.assign(std::size_t(kPrefixCells) + 1, glm::dvec4(0.0));
  prefixScale_ = double(kPrefixCells) / (hi - lo);
  const double h = (hi - lo) / kPrefixCells;
  const double gx[3] = {-std::sqrt(0.6), 0.0, std::sqrt(0.6)}, gw[3] = {5.0 / 9.0, 8.0 / 9.0, 5.0 / 9.0};
  std::vector<double> cuts;
  for (int g = 0; g < kPrefixCells; ++g) {
    const double a = lo + h * g, b = g + 1 == kPrefixCells ? hi : lo + h * (g + 1);
    cuts.assign({a});
    for (const double p : fn.v)
      if (p > a && p < b) cuts.push_back(p);
    cuts.push_back(b);
    glm::dvec4 sum(0.0);
    for (std::size_t c = 0; c + 1 < cuts.size(); ++c) {
      const double m = 0.5 * (cuts[c] + cuts[c + 1]), r = 0.5 * (cuts[c + 1] - cuts[c]);
      for (int q = 0; q < 3; ++q) sum += emissionExtinction(fn(m + r * gx[q]), opacityUnitMm) * (gw[q] * r);
    }
    prefix_[std::size_t(g) + 1] = prefix_[std::size_t(g)] + sum;
  }

  // The warped axis: a quarter of the cells by length, three quarters shared by the segments
  // where the function changes, each spreading its share with density 1 / (w + d) at distance d
  // from the segment (w its width): a slab from a value d away across the feature has an opacity
  // that changes over a scale of d, so its entries keep the same relative spacing at every d.
  struct Feature {
    double a, b;
  };
  std::vector<Feature> features;
  for (std::size_t i = 0; i + 1 < fn.v.size(); ++i)
    if (fn.v[i + 1] > fn.v[i] && fn.c[i] != fn.c[i + 1]) features.push_back({fn.v[i], fn.v[i + 1]});
  axis_.resize(axisSize);
  std::vector<double> axisValue(axisSize), density(axisSize, 1.0 / (hi - lo));
  for (int m = 0; m < axisSize; ++m)
    axisValue[std::size_t(m)] = float(lo + (hi - lo) * double(m) / double(axisSize - 1));
  const double spacing = (hi - lo) / double(axisSize - 1);
  if (!features.empty()) {
    for (double& d : density) d *= 0.25;
    std::vector<double> bump(axisSize);
    for (const Feature& ft : features) {
      const double w = std::max(ft.b - ft.a, 2.0 * spacing);
      double mass = 0.0;
      for (int m = 0; m < axisSize; ++m) {
        const double v = axisValue[std::size_t(m)];
        const double dist = v < ft.a ? ft.a - v : (v > ft.b ? v - ft.b : 0.0);
        bump[std::size_t(m)] = 1.0 / (w + dist);
        mass += bump[std::size_t(m)] * spacing;
      }
      for (int m = 0; m < axisSize; ++m)
        density[std::size_t(m)] += 0.75 / double(features.size()) * bump[std::size_t(m)] / mass;
    }
  }
  std::vector<double> cum(axisSize, 0.0);
  for (int m = 1; m < axisSize; ++m)
    cum[std::size_t(m)] = cum[std::size_t(m) - 1] + 0.5 * (density[std::size_t(m) - 1] + density[std::size_t(m)]) *
                                                        (axisValue[std::size_t(m)] - axisValue[std::size_t(m) - 1]);
  const double cells = double(size_ - 1);
  for (int m = 0; m < axisSize; ++m)
    axis_[std::size_t(m)] = float(std::clamp(cells * cum[std::size_t(m)] / cum.back(), 0.0, cells));
  axisScale_ = float(axisSize - 1) / (hi_ - lo_);

  // Entry values: the inverse of coordinate()'s piecewise-linear map through the dense table.
  std::vector<double> value(static_cast<std::size_t>(size_));
  for (int i = 0; i < size_; ++i) {
    const double u = double(i);
    std::size_t m = std::size_t(std::upper_bound(axis_.begin(), axis_.end(), float(u)) - axis_.begin());
    m = std::clamp<std::size_t>(m, 1, axisSize - 1);
    const double a0 = axis_[m - 1], a1 = axis_[m];
    const double f = a1 > a0 ? std::clamp((u - a0) / (a1 - a0), 0.0, 1.0) : 0.0;
    value[std::size_t(i)] = axisValue[m - 1] + (axisValue[m] - axisValue[m - 1]) * f;
  }
  values_.assign(value.begin(), value.end());
  entries_.resize(std::size_t(size_) * std::size_t(size_));
  parallelFor(0, size_, [&](std::int64_t j) {
    for (int i = 0; i < size_; ++i)
      entries_[std::size_t(i) + std::size_t(size_) * std::size_t(j)] =
          glm::vec4(integrate(value[std::size_t(i)], value[std::size_t(j)]));
  });
}

void PreIntegrationTable::widen(float& lo, float& hi) const {
  if (size_ == 0 || std::isnan(lo) || std::isnan(hi)) return;
  const int ia = std::max(0, int(coordinate(lo)) - 1);
  const int ib = std::min(size_ - 1, int(coordinate(hi)) + 2);
  const float pad = 2.0f * (hi_ - lo_) / float(kPrefixCells);
  lo = std::min(lo, values_[std::size_t(ia)]) - pad;
  hi = std::max(hi, values_[std::size_t(ib)]) + pad;
}

glm::dvec4 PreIntegrationTable::prefixAt(double v) const {
  const double x = std::clamp((v - double(lo_)) * prefixScale_, 0.0, double(kPrefixCells));
  const int g = std::min(int(x), kPrefixCells - 1);
  const double f = x - g;
  return prefix_[std::size_t(g)] + (prefix_[std::size_t(g) + 1] - prefix_[std::size_t(g)]) * f;
}

glm::dvec4 PreIntegrationTable::integrate(double sf, double sb, int subSlabs) const {
  if (size_ == 0) return glm::dvec4(0.0);
  sf = std::clamp(std::isnan(sf) ? double(lo_) : sf, double(lo_), double(hi_));
  sb = std::clamp(std::isnan(sb) ? double(lo_) : sb, double(lo_), double(hi_));
  const int n = std::max(subSlabs, 1);
  const double len = step_ / n, tiny = 1e-7 * (double(hi_) - double(lo_));
  // The cell slope of the prefix integrals: for a sub-slab within one prefix cell this is what
  // differences of the prefix give, so constant and near-constant slabs agree.
  glm::dvec3 colour(0.0);
  double alpha = 0.0;
  for (int p = 0; p < n; ++p) {
    const double x0 = sf + (sb - sf) * p / n, x1 = sf + (sb - sf) * (p + 1) / n;
    glm::dvec4 ce;  // mean (colour * sigma, sigma) over the sub-slab
    if (std::fabs(x1 - x0) > tiny) {
      ce = (prefixAt(x1) - prefixAt(x0)) / (x1 - x0);
    } else {
      const double x = 0.5 * (x0 + x1);
      const double g = std::clamp(std::floor((x - double(lo_)) * prefixScale_), 0.0, double(kPrefixCells - 1));
      ce = (prefix_[std::size_t(g) + 1] - prefix_[std::size_t(g)]) * prefixScale_;
    }
    if (!(ce.a > 0.0)) continue;
    const double a = -std::expm1(-ce.a * len);
    colour += (1.0 - alpha) * (glm::dvec3(ce) / ce.a) * a;
    alpha += (1.0 - alpha) * a;
  }
  return glm::dvec4(colour, alpha);
}

std::shared_ptr<const PreIntegrationTable> PreIntegrationTable::shared(const TransferFunction& tf, double dataLo,
                                                                       double dataHi, double stepMm,
                                                                       double opacityUnitMm, int size) {
  static std::mutex mutex;
  static std::list<std::pair<std::vector<double>, std::shared_ptr<const PreIntegrationTable>>> recent;
  constexpr std::size_t capacity = 32;
  std::vector<double> key{dataLo, dataHi, stepMm, opacityUnitMm, double(size)};
  for (const TransferPoint& p : tf.points()) key.insert(key.end(), {p.value, p.rgb.r, p.rgb.g, p.rgb.b, p.alpha});
  const auto same = [&](const auto& e) {
    return e.first.size() == key.size() &&
           std::equal(key.begin(), key.end(), e.first.begin(), [](double a, double b) {
             return a == b || (std::isnan(a) && std::isnan(b));
           });
  };
  {
    std::lock_guard<std::mutex> lock(mutex);
    const auto it = std::find_if(recent.begin(), recent.end(), same);
    if (it != recent.end()) {
      recent.splice(recent.begin(), recent, it);
      return recent.front().second;
    }
  }
  auto table = std::make_shared<const PreIntegrationTable>(tf, dataLo, dataHi, stepMm, opacityUnitMm, size);
  std::lock_guard<std::mutex> lock(mutex);
  if (std::none_of(recent.begin(), recent.end(), same)) recent.emplace_front(key, table);
  if (recent.size() > capacity) recent.pop_back();
  return table;
}

}  // namespace vobj::render
