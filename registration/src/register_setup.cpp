// The parts of registerVolumes() that need no ITK: names, defaults, thresholds, initialisation.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

#include "vobj/registration/initial_alignment.h"
#include "vobj/registration/register.h"

namespace vobj::registration {

const char* toString(Mode m) { return m == Mode::Rigid ? "rigid" : "affine"; }
const char* toString(Metric m) {
  switch (m) {
    case Metric::MattesMI: return "mi";
    case Metric::MeanSquares: return "ms";
    case Metric::Correlation: break;
  }
  return "cc";
}
const char* toString(Init i) {
  switch (i) {
    case Init::Auto: return "auto";
    case Init::Frame: return "frame";
    case Init::Moments: return "moments";
    case Init::Centres: break;
  }
  return "centres";
}
const char* toString(Sampling s) { return s == Sampling::Random ? "random" : "regular"; }
const char* toString(Optimiser o) { return o == Optimiser::Stochastic ? "stochastic" : "regular-step"; }
const char* toString(RegistrationError::Reason r) {
  using R = RegistrationError::Reason;
  switch (r) {
    case R::NoOverlap: return "no overlap";
    case R::ConstantImage: return "constant image";
    case R::TooFewSamples: return "too few samples";
    case R::Diverged: return "diverged";
    case R::NotImproved: return "not improved";
    case R::Cancelled: break;
  }
  return "cancelled";
}

namespace {
std::string describe(RegistrationError::Reason r, const std::string& message, int level, double lastMetric) {
  std::string s = std::string(toString(r)) + ": " + message;
  if (level >= 0) s += " (level " + std::to_string(level + 1);
  if (level >= 0 && std::isfinite(lastMetric)) {
    char buf[64];
    std::snprintf(buf, sizeof buf, ", last metric %.6g", lastMetric);
    s += buf;
  }
  if (level >= 0) s += ")";
  return s;
}
}  // namespace

RegistrationError::RegistrationError(Reason reason, std::string message, int level, double lastMetric,
                                     ErrorContext context)
    : Error(describe(reason, message, level, lastMetric), std::move(context)),
      reason_(reason),
      level_(level),
      lastMetric_(lastMetric) {}

std::vector<Level> defaultLevels(int count) {
  if (count < 1 || count > 8) throw ArgumentError("levels: 1 to 8 pyramid levels, not " + std::to_string(count));
  std::vector<Level> levels;
  for (int l = count - 1; l >= 0; --l) {
    const int shrink = 1 << l;
    levels.push_back({shrink, l == 0 ? 0.0 : 0.5 * shrink});
  }
  return levels;
}

double bodyThreshold(const Volume& v) {
  if (v.metadata.modality == "CT" || v.metadata.valueUnit == "HU") return -500.0;
  // Percentiles of about a million voxels taken at a fixed stride: cheap and deterministic.
  const std::int64_t n = v.voxelCount();
  const std::int64_t stride = std::max<std::int64_t>(1, n / 1000000);
  std::vector<double> values;
  values.reserve(std::size_t(n / stride + 1));
  for (std::int64_t i = 0; i < n; i += stride) {
    const double x = v.storedValue(std::size_t(i)) * v.rescaleSlope + v.rescaleIntercept;
    if (std::isfinite(x)) values.push_back(x);
  }
  if (values.empty()) return 0.0;
  auto at = [&](double q) {
    auto it = values.begin() + std::ptrdiff_t(q * double(values.size() - 1));
    std::nth_element(values.begin(), it, values.end());
    return *it;
  };
  const double lo = at(0.01), hi = at(0.99);
  return lo + 0.05 * (hi - lo);
}

namespace {
dvec3 geometricCentre(const Volume& v) { return v.worldPosition(0.5 * dvec3(v.dims() - glm::ivec3(1))); }

Initialisation fromCentres(const Volume& fixed, const Volume& moving, const std::string& why) {
  const dvec3 d = geometricCentre(fixed) - geometricCentre(moving);
  char buf[160];
  std::snprintf(buf, sizeof buf, "geometric centres of the grids aligned (translation %.1f, %.1f, %.1f mm)", d.x, d.y,
                d.z);
  return {Init::Centres, translation(d), std::string(buf) + why};
}
}  // namespace

Initialisation chooseInitialisation(const Volume& fixed, const Volume& moving, const RegistrationParams& params) {
  switch (params.init) {
    case Init::Frame:
      return {Init::Frame, dmat4(1.0), "identity: patient coordinates taken as they are"};
    case Init::Centres: return fromCentres(fixed, moving, "");
    case Init::Moments: {
      const Alignment a = momentsAlignment(fixed, bodyThreshold(fixed), moving, bodyThreshold(moving));
      return {Init::Moments, a.fixedFromMoving, a.note};
    }
    case Init::Auto: break;
  }
  if (const auto f = frameOfReferenceShortcut(fixed, moving)) return {Init::Frame, f->fixedFromMoving, f->note};
  const auto cf = centreOfMass(fixed, bodyThreshold(fixed));
  const auto cm = centreOfMass(moving, bodyThreshold(moving));
  if (cf && cm) {
    const dvec3 d = *cf - *cm;
    char buf[200];
    std::snprintf(buf, sizeof buf,
                  "centres of mass of the bodies aligned (translation %.1f, %.1f, %.1f mm), no common Frame of "
                  "Reference",
                  d.x, d.y, d.z);
    return {Init::Moments, translation(d), buf};
  }
  return fromCentres(fixed, moving, ": a volume has no voxel above its body threshold");
}

void flagSuspect(const Volume& moving, RegistrationResult& r) {
  const glm::ivec3 n = moving.dims() - glm::ivec3(1);
  const double diagonal = glm::length(moving.worldPosition(dvec3(n)) - moving.worldPosition(dvec3(0.0)));
  double worst = 0.0;
  for (int c = 0; c < 8; ++c) {
    const dvec3 corner = moving.worldPosition(dvec3(c & 1 ? n.x : 0, c & 2 ? n.y : 0, c & 4 ? n.z : 0));
    worst = std::max(worst, glm::length(transformPoint(r.fixedFromMoving, corner) -
                                        transformPoint(r.init.fixedFromMoving, corner)));
  }
  r.maxDisplacementMm = worst;
  if (worst > diagonal) {
    r.suspect = true;
    char buf[200];
    std::snprintf(buf, sizeof buf,
                  "suspect result: it moves the moving volume by up to %.0f mm from the initialisation, more than "
                  "its own extent (%.0f mm)",
                  worst, diagonal);
    r.warnings.emplace_back(buf);
  }
}

}  // namespace vobj::registration
