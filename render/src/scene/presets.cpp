#include "vobj/render/scene/presets.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <limits>

#include "vobj/core/error.h"

namespace vobj::render {

double Histogram::percentile(double fraction) const {
  std::uint64_t total = 0;
  for (auto c : counts) total += c;
  if (total == 0 || counts.empty()) return lo;
  const double want = std::clamp(fraction, 0.0, 1.0) * double(total);
  std::uint64_t seen = 0;
  const double width = (hi - lo) / double(counts.size());
  for (std::size_t i = 0; i < counts.size(); ++i) {
    seen += counts[i];
    if (double(seen) >= want) return lo + width * double(i + 1);
  }
  return hi;
}

std::vector<double> Histogram::logScaled() const {
  std::uint64_t most = 0;
  for (auto c : counts) most = std::max(most, c);
  std::vector<double> out(counts.size(), 0.0);
  if (most == 0) return out;
  const double norm = std::log1p(double(most));
  for (std::size_t i = 0; i < counts.size(); ++i) out[i] = std::log1p(double(counts[i])) / norm;
  return out;
}

Histogram computeHistogram(const Volume& volume, int bins) {
  if (bins < 1) throw ArgumentError("a histogram needs at least one bin");
  Histogram h;
  h.counts.assign(std::size_t(bins), 0);
  const double slope = volume.rescaleSlope, intercept = volume.rescaleIntercept;
  visitVoxelType(volume.type(), [&](auto tag) {
    using T = decltype(tag);
    const auto v = volume.voxels<T>();
    double lo = std::numeric_limits<double>::infinity(), hi = -lo;
    for (const T s : v) {
      const double x = double(s) * slope + intercept;
      if (!std::isfinite(x)) continue;
      lo = std::min(lo, x);
      hi = std::max(hi, x);
    }
    if (!(lo <= hi)) {  // nothing finite
      h.nonFinite = std::uint64_t(v.size());
      return 0;
    }
    h.lo = lo;
    h.hi = hi;
    const double scale = hi > lo ? double(bins) / (hi - lo) : 0.0;
    for (const T s : v) {
      const double x = double(s) * slope + intercept;
      if (!std::isfinite(x)) {
        ++h.nonFinite;
        continue;
      }
      const int b = std::min(bins - 1, int((x - lo) * scale));
      ++h.counts[std::size_t(b)];
    }
    return 0;
  });
  return h;
}

const Histogram& histogramOf(const DataSource& source) {
  return source.derived<Histogram>("histogram", [&source] { return computeHistogram(source.volume()); });
}

namespace {
using P = TransferPoint;

std::string upper(std::string s) {
  for (char& c : s) c = char(std::toupper(static_cast<unsigned char>(c)));
  return s;
}

// Points given on [0, 1] of the histogram's robust range (1st to 99th percentile).
TransferFunction onRange(const Histogram& h, std::vector<P> unit) {
  const double lo = h.percentile(0.01), hi = std::max(h.percentile(0.99), lo + 1e-6);
  for (auto& p : unit) p.value = float(lo + p.value * (hi - lo));
  return TransferFunction(std::move(unit));
}
TransferFunction scaled(std::vector<P> points, double factor) {
  for (auto& p : points) p.value = float(p.value / factor);
  return TransferFunction(std::move(points));
}
}  // namespace

const std::vector<Preset>& presets() {
  static const std::vector<Preset> all{
      {"CT bone", "CT", "HU"},
      {"CT soft tissue", "CT", "HU"},
      {"CT lung", "CT", "HU"},
      {"CT vessels", "CT", "HU"},
      {"CT fusion", "CT", "HU"},
      {"PET hot iron", "PT", "SUV"},
      {"PET rainbow", "PT", "SUV"},
      {"MR", "MR", ""},
      {"Ramp", "", ""},
  };
  return all;
}

std::vector<Preset> presetsFor(const std::string& modality) {
  std::vector<Preset> out;
  const std::string m = upper(modality);
  for (const auto& p : presets())
    if (!p.modality.empty() && p.modality == m) out.push_back(p);
  for (const auto& p : presets())
    if (p.modality.empty()) out.push_back(p);
  return out;
}

TransferFunction makePreset(const std::string& name, const Histogram& h, double suvFactor) {
  if (!(suvFactor > 0.0) || !std::isfinite(suvFactor)) throw ArgumentError("SUV factor must be positive");
  const glm::vec3 ivory{1.0f, 0.95f, 0.85f}, flesh{0.85f, 0.45f, 0.35f}, red{0.9f, 0.1f, 0.1f};
  // CT values are Hounsfield units: air -1000, lung -900..-500, fat -100, soft tissue 20..80,
  // contrast-filled vessels 150..400, bone 300..2000.
  if (name == "CT bone")
    return TransferFunction(
        {P{150.0f, ivory, 0.0f}, P{300.0f, ivory, 0.35f}, P{1000.0f, {1, 1, 0.97f}, 0.9f}});
  if (name == "CT soft tissue")
    return TransferFunction({P{-200.0f, flesh, 0.0f}, P{0.0f, flesh, 0.01f},
                             P{80.0f, {0.9f, 0.5f, 0.4f}, 0.04f}, P{300.0f, ivory, 0.3f},
                             P{1000.0f, {1, 1, 0.95f}, 0.8f}});
  if (name == "CT lung")
    return TransferFunction({P{-1000.0f, {0.9f, 0.6f, 0.6f}, 0.0f}, P{-900.0f, {0.9f, 0.6f, 0.6f}, 0.01f},
                             P{-600.0f, {0.95f, 0.7f, 0.65f}, 0.04f}, P{-400.0f, {0.95f, 0.7f, 0.65f}, 0.0f},
                             P{200.0f, ivory, 0.0f}, P{600.0f, ivory, 0.3f}});
  if (name == "CT vessels")
    return TransferFunction({P{120.0f, red, 0.0f}, P{200.0f, red, 0.25f}, P{400.0f, {1.0f, 0.4f, 0.3f}, 0.5f},
                             P{600.0f, ivory, 0.6f}});
  // Context for a PET/CT fusion: bone, and soft tissue so faint that 20 cm of body stay about
  // two thirds transparent (0.002 per mm), so a PET inside shows through.
  if (name == "CT fusion")
    return TransferFunction({P{-300.0f, {0.8f, 0.8f, 0.8f}, 0.0f}, P{-100.0f, {0.8f, 0.8f, 0.8f}, 0.002f},
                             P{150.0f, {0.8f, 0.8f, 0.8f}, 0.002f}, P{250.0f, ivory, 0.0f},
                             P{400.0f, ivory, 0.4f}, P{1000.0f, {1, 1, 0.97f}, 0.7f}});
  // PET values in SUV (g/ml): background below 1, liver about 2, lesions 4 and up.
  if (name == "PET hot iron")
    // Liver and blood pool (SUV 2-2.5) stay a faint haze; lesions (4 and up) stand out.
    return scaled({P{0.5f, {0, 0, 0}, 0.0f}, P{2.0f, {0.5f, 0, 0}, 0.0f}, P{3.0f, {0.9f, 0.1f, 0}, 0.03f},
                   P{5.0f, {1.0f, 0.5f, 0}, 0.2f}, P{10.0f, {1, 1, 0.2f}, 0.6f}, P{20.0f, {1, 1, 1}, 0.9f}},
                  suvFactor);
  if (name == "PET rainbow")
    return scaled({P{0.5f, {0.1f, 0, 0.5f}, 0.0f}, P{2.0f, {0, 0.2f, 1}, 0.02f},
                   P{4.0f, {0, 0.9f, 0.3f}, 0.1f}, P{7.0f, {1, 0.9f, 0}, 0.3f}, P{10.0f, {1, 0.1f, 0}, 0.6f}},
                  suvFactor);
  // MR intensities have no absolute scale: grey ramp over the histogram's robust range.
  if (name == "MR")
    return onRange(h, {P{0.15f, {0.8f, 0.8f, 0.8f}, 0.0f}, P{0.5f, {0.9f, 0.9f, 0.9f}, 0.05f},
                       P{1.0f, {1, 1, 1}, 0.4f}});
  if (name == "Ramp") return onRange(h, {P{0.2f, {1, 0.8f, 0.6f}, 0.0f}, P{1.0f, {1, 0.9f, 0.8f}, 0.5f}});
  throw ArgumentError("unknown transfer-function preset '" + name + "'");
}

TransferFunction defaultTransfer(const Volume& volume, const Histogram& h) {
  const VolumeMetadata& m = volume.metadata;
  const std::string modality = upper(m.modality);
  if (modality == "PT") {
    if (upper(m.valueUnit) == "SUV" || upper(m.valueUnit) == "G/ML") return makePreset("PET hot iron", h);
    if (m.suvFactor && *m.suvFactor > 0.0) return makePreset("PET hot iron", h, *m.suvFactor);
    return makePreset("Ramp", h);  // no SUV: the SUV preset would be placed at arbitrary values
  }
  return makePreset(presetsFor(modality).front().name, h);
}

}  // namespace vobj::render
