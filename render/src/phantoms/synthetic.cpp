#include "vobj/render/phantoms/synthetic.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <numbers>

#include "vobj/core/error.h"
#include "vobj/core/parallel.h"
#include "vobj/core/voxel_ranges.h"

namespace vobj::render::synth {

namespace {

double smoothstep(double e0, double e1, double x) {
  if (e1 <= e0) return x < e0 ? 0.0 : 1.0;
  const double t = std::clamp((x - e0) / (e1 - e0), 0.0, 1.0);
  return t * t * (3.0 - 2.0 * t);
}

dvec3 extentOf(glm::ivec3 dims, dvec3 spacing) {
  return dvec3(dims) * spacing;
}

void checkGrid(glm::ivec3 dims, dvec3 spacing) {
  if (dims.x <= 0 || dims.y <= 0 || dims.z <= 0)
    throw ArgumentError("synthetic volume: dimensions must be positive");
  if (!(spacing.x > 0.0 && spacing.y > 0.0 && spacing.z > 0.0) ||
      !std::isfinite(spacing.x + spacing.y + spacing.z))
    throw ArgumentError("synthetic volume: spacing must be positive and finite");
}

dvec3 normalised(const dvec3& p, glm::ivec3 dims, dvec3 spacing) {
  return p / (0.5 * extentOf(dims, spacing));
}

// The phantom's ventricle in the static torso volumes: end diastole for CT and labels, the
// time-averaged heart (30 % of the cycle) for PET, as in vobj-phantoms.
const LeftVentricle& ctVentricle() {
  static const LeftVentricle lv = LeftVentricle::atPhase(0.0);
  return lv;
}
const LeftVentricle& petVentricle() {
  static const LeftVentricle lv = LeftVentricle::atPhase(0.3);
  return lv;
}

}  // namespace

dmat4 centeredWorldFromVoxel(glm::ivec3 dims, dvec3 spacing) {
  const dvec3 origin = -0.5 * (dvec3(dims) - 1.0) * spacing;
  return translation(origin) * scaling(spacing);
}

double hashNoise(int i, int j, int k, std::uint32_t seed) {
  std::uint32_t h = seed * 0x9E3779B9u;
  h ^= std::uint32_t(i) * 0x85EBCA6Bu;
  h = (h ^ (h >> 13)) * 0xC2B2AE35u;
  h ^= std::uint32_t(j) * 0x27D4EB2Fu;
  h = (h ^ (h >> 15)) * 0x165667B1u;
  h ^= std::uint32_t(k) * 0x9E3779B1u;
  h = (h ^ (h >> 16)) * 0x85EBCA77u;
  h ^= h >> 13;
  return double(h) / double(0xFFFFFFFFu) * 2.0 - 1.0;
}

namespace {

// A volume whose rows (j, k) row(v, j, k) writes, every voxel of it, slices in parallel. Each
// slice's block ranges are taken right after it is written, while it is in cache, so the
// renderers' octrees need no pass over the voxels (voxel_ranges.h).
Volume fillByRows(glm::ivec3 dims, const dmat4& worldFromVoxel, VoxelType type,
                  const std::function<void(Volume&, int, int)>& row) {
  Volume v(dims, type, worldFromVoxel, VoxelInit::Uninitialized);
  auto ranges = std::make_shared<VoxelRanges>(dims, type);
  const std::byte* bytes = v.rawBytes().data();
  const std::size_t sliceBytes = std::size_t(dims.x) * std::size_t(dims.y) * voxelSize(type);
  parallelFor(0, dims.z, [&](std::int64_t k) {
    for (int j = 0; j < dims.y; ++j) row(v, j, int(k));
    ranges->addSlice(int(k), bytes + sliceBytes * std::size_t(k));
  });
  v.setRanges(std::move(ranges));
  return v;
}

}  // namespace

Volume makeVolume(glm::ivec3 dims, const dmat4& worldFromVoxel, VoxelType type,
                  const std::function<double(const dvec3&)>& f) {
  return fillByRows(dims, worldFromVoxel, type, [&](Volume& v, int j, int k) {
    for (int i = 0; i < dims.x; ++i)
      v.setStoredValue(v.index(i, j, k), f(transformPoint(worldFromVoxel, dvec3(i, j, double(k)))));
  });
}

Volume makeVolume(glm::ivec3 dims, dvec3 spacing, VoxelType type,
                  const std::function<double(const dvec3&)>& f) {
  checkGrid(dims, spacing);
  return makeVolume(dims, centeredWorldFromVoxel(dims, spacing), type, f);
}

Volume makeSlab(glm::ivec3 dims, dvec3 spacing, double value, VoxelType type) {
  return makeVolume(dims, spacing, type, [value](const dvec3&) { return value; });
}

Volume makeLinearRamp(glm::ivec3 dims, dvec3 spacing, glm::dvec4 c, VoxelType type) {
  checkGrid(dims, spacing);
  const dmat4 w = centeredWorldFromVoxel(dims, spacing);
  const dmat4 vfw = invertAffine(w);
  return makeVolume(dims, w, type, [&](const dvec3& p) {
    const dvec3 ijk = glm::round(transformPoint(vfw, p));  // exact integers: no round-off in the ramp
    return c.x * ijk.x + c.y * ijk.y + c.z * ijk.z + c.w;
  });
}

Volume makeBall(glm::ivec3 dims, dvec3 spacing, double radiusMm, double inside, double outside,
                double falloffMm, VoxelType type) {
  return makeVolume(dims, spacing, type, [=](const dvec3& p) {
    const double r = glm::length(p);
    return outside + (inside - outside) * (1.0 - smoothstep(radiusMm - falloffMm, radiusMm + falloffMm, r));
  });
}

Volume makeGradientBlob(glm::ivec3 dims, dvec3 spacing, double peak, VoxelType type) {
  const dvec3 h = 0.5 * extentOf(dims, spacing);
  struct G {
    dvec3 c, s;
    double w;
  };
  const G g[] = {{{-0.25, -0.1, 0.15}, {0.35, 0.25, 0.3}, 1.0},
                 {{0.3, 0.15, -0.2}, {0.2, 0.3, 0.25}, 0.8},
                 {{0.05, 0.3, 0.35}, {0.15, 0.15, 0.2}, 0.6}};
  return makeVolume(dims, spacing, type, [=](const dvec3& p) {
    const dvec3 q = p / h;
    double v = 0.0;
    for (const G& x : g) {
      const dvec3 d = (q - x.c) / x.s;
      v += x.w * std::exp(-0.5 * glm::dot(d, d));
    }
    return std::min(peak, peak * v);
  });
}

const char* torsoLabelName(int label) {
  switch (label) {
    case kTorsoAir:
      return "air";
    case kTorsoSoftTissue:
      return "soft tissue";
    case kTorsoLung:
      return "lung";
    case kTorsoBone:
      return "bone";
    case kTorsoHeart:
      return "heart";
    case kTorsoLiver:
      return "liver";
    case kTorsoKidney:
      return "kidney";
    case kTorsoVessel:
      return "vessel";
    default:
      return "unknown";
  }
}

dvec3 torsoPhantomPoint(const dvec3& world, glm::ivec3 dims, dvec3 spacing) {
  return 0.5 * (kTorsoLo + kTorsoHi) + normalised(world, dims, spacing) * (0.5 * (kTorsoHi - kTorsoLo));
}

Volume makeTorsoCt(glm::ivec3 dims, dvec3 spacing, VoxelType type, std::uint32_t seed) {
  checkGrid(dims, spacing);
  const dmat4 w = centeredWorldFromVoxel(dims, spacing);
  const dmat4 vfw = invertAffine(w);
  Volume v = makeVolume(dims, w, type, [&](const dvec3& p) {
    const Tissue s = torsoTissue(torsoPhantomPoint(p, dims, spacing), &ctVentricle());
    if (s.label == kTorsoAir) return double(s.hu);
    const glm::ivec3 ijk(glm::round(transformPoint(vfw, p)));
    return s.hu + 10.0 * hashNoise(ijk.x, ijk.y, ijk.z, seed);
  });
  v.metadata.modality = "CT";
  v.metadata.valueUnit = "HU";
  v.metadata.seriesDescription = "synthetic torso CT";
  v.metadata.frameOfReferenceUid = "vobj.synthetic.torso";
  return v;
}

Volume makeTorsoLabels(glm::ivec3 dims, dvec3 spacing, VoxelType type) {
  if (type == VoxelType::Float32) throw ArgumentError("torso labels need an integer voxel type");
  Volume v = makeVolume(dims, spacing, type, [&](const dvec3& p) {
    return double(torsoTissue(torsoPhantomPoint(p, dims, spacing), &ctVentricle()).label);
  });
  v.metadata.seriesDescription = "synthetic torso labels";
  v.metadata.frameOfReferenceUid = "vobj.synthetic.torso";
  return v;
}

Volume makeTorsoPet(glm::ivec3 dims, dvec3 spacing, VoxelType type, double lesionSuv) {
  Volume v = makeVolume(dims, spacing, type, [&](const dvec3& p) {
    return double(torsoTissue(torsoPhantomPoint(p, dims, spacing), &petVentricle(), lesionSuv / 8.0).suv);
  });
  v.metadata.modality = "PT";
  v.metadata.valueUnit = "SUV";
  v.metadata.seriesDescription = "synthetic torso PET";
  v.metadata.frameOfReferenceUid = "vobj.synthetic.torso";
  return v;
}

namespace {

// The beating ventricle of makeCardiacPhase(): a function of the distance d = |(x, y, z / 1.4)| from
// the grid centre alone, constant (the clamped ends of its two smoothsteps) except in two shells
// of width 2 soft around the cavity radius rc and the wall's outer radius rc + wall.
struct CardiacShape {
  double rc = 0, wall = 0, soft = 0;

  static double value(double inWall, double inPool) { return 40.0 + 60.0 * inWall + 200.0 * inPool; }
  double at(const dvec3& p) const {
    const double d = glm::length(p / dvec3(1.0, 1.0, 1.4));
    const double inPool = 1.0 - smoothstep(rc - soft, rc + soft, d);
    const double inWall = 1.0 - smoothstep(rc + wall - soft, rc + wall + soft, d);
    return value(inWall, inPool);
  }
};

CardiacShape cardiacShape(int phase, int phaseCount, glm::ivec3 dims, dvec3 spacing) {
  if (phaseCount <= 0 || phase < 0 || phase >= phaseCount)
    throw ArgumentError("cardiac phantom: phase must be in [0, phase_count)");
  checkGrid(dims, spacing);
  const dvec3 e = extentOf(dims, spacing);
  const double m = std::min({e.x, e.y, e.z});
  const double r0 = 0.22 * m;
  CardiacShape s;
  s.wall = 0.08 * m;
  s.rc = r0 * (1.0 - 0.25 * (1.0 - std::cos(2.0 * std::numbers::pi * phase / phaseCount)) / 2.0);
  s.soft = 1.5 * std::min({spacing.x, spacing.y, spacing.z});
  return s;
}

// Index spans of a row of voxels x_i = x0 + i sx (sx > 0) at squared distance c from the centre in
// the other two coordinates, for a sphere of radius r: `inside` holds only voxels with
// x_i^2 + c < r^2, everything outside `near` has x_i^2 + c > r^2, each with a margin of a voxel
// (far beyond rounding), so the voxels between the spans are the only ones left to evaluate.
struct RowSpan {
  int lo = 0, hi = 0;  // [lo, hi)
};
// Voxels [index, index + count) of v set to `value`: the first as setStoredValue() rounds it, its
// bytes copied to the rest in doubling blocks.
void fillStored(Volume& v, std::size_t index, std::size_t count, double value) {
  if (count == 0) return;
  v.setStoredValue(index, value);
  const std::size_t total = count * voxelSize(v.type());
  std::byte* first = v.rawBytes().data() + index * voxelSize(v.type());
  for (std::size_t done = voxelSize(v.type()); done < total;) {
    const std::size_t n = std::min(done, total - done);
    std::memcpy(first + done, first, n);
    done += n;
  }
}
RowSpan clampedSpan(double lo, double hi, int n) {
  const auto c = [n](double v) { return int(std::clamp(v, 0.0, double(n))); };
  RowSpan s{c(lo), c(hi)};
  if (s.hi < s.lo) s.hi = s.lo;
  return s;
}
RowSpan insideSpan(double r, double c, double x0, double sx, int n) {
  if (!(r > 0.0) || r * r - c <= 0.0) return {};
  const double h = std::sqrt(r * r - c);
  return clampedSpan(std::floor((-h - x0) / sx) + 2.0, std::ceil((h - x0) / sx) - 1.0, n);
}
RowSpan nearSpan(double r, double c, double x0, double sx, int n) {
  if (c > r * r * (1.0 + 1e-9) + 1e-300) return {};
  const double h = std::sqrt(std::max(0.0, r * r - c)) + sx;
  return clampedSpan(std::floor((-h - x0) / sx) - 1.0, std::ceil((h - x0) / sx) + 2.0, n);
}

}  // namespace

Volume makeCardiacPhase(int phase, int phaseCount, glm::ivec3 dims, dvec3 spacing, VoxelType type) {
  const CardiacShape shape = cardiacShape(phase, phaseCount, dims, spacing);
  const dmat4 w = centeredWorldFromVoxel(dims, spacing);
  // Per row, the constant spans (cavity 300, wall 100, outside 40) are filled at once and only the
  // voxels in the two shells are evaluated: a few dozen of a row's hundreds, with the values of
  // evaluating every voxel (tests/render/test_synthetic.cpp).
  const double r1 = shape.rc - shape.soft, r2 = shape.rc + shape.soft;
  const double r3 = shape.rc + shape.wall - shape.soft, r4 = shape.rc + shape.wall + shape.soft;
  const double pool = CardiacShape::value(1.0, 1.0), wall = CardiacShape::value(1.0, 0.0),
               outside = CardiacShape::value(0.0, 0.0);
  const int n = dims.x;
  Volume v = fillByRows(dims, w, type, [&](Volume& vol, int j, int k) {
    const dvec3 p0 = transformPoint(w, dvec3(0.0, j, double(k)));
    const double c = p0.y * p0.y + (p0.z / 1.4) * (p0.z / 1.4);
    const double x0 = p0.x, sx = spacing.x;
    const std::size_t row = vol.index(0, j, k);
    const RowSpan near = nearSpan(r4, c, x0, sx, n);
    fillStored(vol, row, std::size_t(near.lo), outside);
    fillStored(vol, row + std::size_t(near.hi), std::size_t(n - near.hi), outside);
    // Cavity, then the wall on either side of the cavity's shell: disjoint, in order.
    const RowSpan cavity = insideSpan(r1, c, x0, sx, n), inWall = insideSpan(r3, c, x0, sx, n),
                  nearCavity = nearSpan(r2, c, x0, sx, n);
    struct Fill {
      RowSpan s;
      double value;
    };
    const Fill fills[] = {{{inWall.lo, std::min(inWall.hi, nearCavity.lo)}, wall},
                          {cavity, pool},
                          {{std::max(inWall.lo, nearCavity.hi), inWall.hi}, wall}};
    int i = near.lo;
    const auto evaluate = [&](int end) {
      for (; i < end; ++i)
        vol.setStoredValue(row + std::size_t(i), shape.at(transformPoint(w, dvec3(i, j, double(k)))));
    };
    for (const Fill& f : fills) {
      const int lo = std::clamp(f.s.lo, i, near.hi), hi = std::clamp(f.s.hi, lo, near.hi);
      if (hi == lo) continue;
      evaluate(lo);
      fillStored(vol, row + std::size_t(lo), std::size_t(hi - lo), f.value);
      i = hi;
    }
    evaluate(near.hi);
  });
  v.metadata.modality = "CT";
  v.metadata.valueUnit = "HU";
  v.metadata.timeIndex = phase;
  v.metadata.timeCount = phaseCount;
  v.metadata.seriesDescription = "synthetic cardiac phase";
  return v;
}

double cardiacPhaseValue(const dvec3& world, int phase, int phaseCount, glm::ivec3 dims, dvec3 spacing) {
  return cardiacShape(phase, phaseCount, dims, spacing).at(world);
}

// ---------------------------------------------------------------------------------------------

namespace {
struct GeneratorInfo {
  const char* name;
  std::vector<std::string> params;
  glm::ivec3 dims;
  dvec3 spacing;
  VoxelType type;
};
const std::vector<GeneratorInfo>& generators() {
  static const std::vector<GeneratorInfo> g = {
      {"slab", {"value"}, {64, 64, 64}, {1, 1, 1}, VoxelType::Float32},
      {"ramp", {"cx", "cy", "cz", "cw"}, {64, 64, 64}, {1, 1, 1}, VoxelType::Float32},
      {"ball", {"radius_mm", "inside", "outside", "falloff_mm"}, {64, 64, 64}, {1, 1, 1}, VoxelType::Float32},
      {"blob", {"peak"}, {64, 64, 64}, {1, 1, 1}, VoxelType::Float32},
      {"torso_ct", {"seed"}, {96, 64, 80}, {4, 4, 4}, VoxelType::Int16},
      {"torso_labels", {}, {96, 64, 80}, {4, 4, 4}, VoxelType::UInt8},
      {"torso_pet", {"lesion_suv"}, {48, 32, 40}, {8, 8, 8}, VoxelType::Float32},
      {"cardiac", {"phase", "phase_count"}, {64, 64, 64}, {1.5, 1.5, 1.5}, VoxelType::Int16},
  };
  return g;
}
const GeneratorInfo* findGenerator(const std::string& name) {
  for (const auto& g : generators())
    if (name == g.name) return &g;
  return nullptr;
}
}  // namespace

std::vector<std::string> phantomGenerators() {
  std::vector<std::string> n;
  for (const auto& g : generators()) n.emplace_back(g.name);
  return n;
}

std::vector<std::string> phantomParameters(const std::string& generator) {
  const GeneratorInfo* g = findGenerator(generator);
  return g ? g->params : std::vector<std::string>{};
}

Volume makePhantom(const PhantomSpec& spec) {
  const GeneratorInfo* g = findGenerator(spec.generator);
  if (!g) {
    std::string known;
    for (const auto& n : phantomGenerators()) known += (known.empty() ? "" : ", ") + n;
    throw ArgumentError("unknown phantom generator '" + spec.generator + "' (known: " + known + ")");
  }
  for (const auto& [k, val] : spec.params) {
    if (std::find(g->params.begin(), g->params.end(), k) == g->params.end())
      throw ArgumentError("phantom '" + spec.generator + "': unknown parameter '" + k + "'");
    if (!std::isfinite(val))
      throw ArgumentError("phantom '" + spec.generator + "': parameter '" + k + "' not finite");
  }
  const auto param = [&](const char* k, double def) {
    const auto it = spec.params.find(k);
    return it == spec.params.end() ? def : it->second;
  };
  const glm::ivec3 dims = spec.dims.value_or(g->dims);
  const dvec3 spacing = spec.spacing.value_or(g->spacing);
  const VoxelType type = spec.type.value_or(g->type);
  checkGrid(dims, spacing);
  const std::string& n = spec.generator;
  if (n == "slab") return makeSlab(dims, spacing, param("value", 100.0), type);
  if (n == "ramp")
    return makeLinearRamp(dims, spacing,
                          {param("cx", 1.0), param("cy", 0.0), param("cz", 0.0), param("cw", 0.0)}, type);
  if (n == "ball") {
    const dvec3 e = extentOf(dims, spacing);
    return makeBall(dims, spacing, param("radius_mm", 0.35 * std::min({e.x, e.y, e.z})),
                    param("inside", 200.0), param("outside", 0.0), param("falloff_mm", 2.0), type);
  }
  if (n == "blob") return makeGradientBlob(dims, spacing, param("peak", 200.0), type);
  if (n == "torso_ct") return makeTorsoCt(dims, spacing, type, std::uint32_t(param("seed", 1.0)));
  if (n == "torso_labels") return makeTorsoLabels(dims, spacing, type);
  if (n == "torso_pet") return makeTorsoPet(dims, spacing, type, param("lesion_suv", 8.0));
  if (n == "cardiac") {
    const double phase = param("phase", 0.0), count = param("phase_count", 10.0);
    if (phase != std::floor(phase) || count != std::floor(count))
      throw ArgumentError("phantom 'cardiac': phase and phase_count must be integers");
    return makeCardiacPhase(int(phase), int(count), dims, spacing, type);
  }
  throw ArgumentError("phantom generator '" + n + "' not implemented");
}

// ---------------------------------------------------------------------------------------------

TransferFunction rampTransfer(float lo, float hi, glm::vec3 rgb, float alphaMax) {
  return TransferFunction({{lo, rgb, 0.0f}, {hi, rgb, alphaMax}});
}

TransferFunction constantTransfer(glm::vec3 rgb, float alpha) {
  return TransferFunction({{0.0f, rgb, alpha}});
}

TransferFunction ctTransfer() {
  return TransferFunction({{-200.0f, {0.8f, 0.4f, 0.3f}, 0.0f},
                           {0.0f, {0.8f, 0.4f, 0.3f}, 0.01f},
                           {150.0f, {0.9f, 0.5f, 0.4f}, 0.03f},
                           {300.0f, {1.0f, 0.95f, 0.85f}, 0.3f},
                           {1000.0f, {1.0f, 1.0f, 0.95f}, 0.8f}});
}

Camera perspectiveCamera(dvec3 target, double distanceMm, dvec3 viewDir, double fovDegrees) {
  Camera c;
  const dvec3 d = glm::normalize(viewDir);
  c.projection = Camera::Projection::Perspective;
  c.target = target;
  c.position = target - d * distanceMm;
  c.up = std::abs(d.z) > 0.99 ? dvec3(0, -1, 0) : dvec3(0, 0, 1);
  c.fovDegrees = fovDegrees;
  return c;
}

Camera orthographicCamera(dvec3 target, double heightMm, dvec3 viewDir, double distanceMm) {
  Camera c = perspectiveCamera(target, distanceMm, viewDir);
  c.projection = Camera::Projection::Orthographic;
  c.heightMm = heightMm;
  return c;
}

Camera framingCamera(dvec3 target, double radiusMm, dvec3 viewDir) {
  const double fov = 30.0;
  return perspectiveCamera(target, 1.05 * radiusMm / std::sin(glm::radians(fov * 0.5)), viewDir, fov);
}

std::shared_ptr<DataSource> makeSource(std::string id, Volume volume, std::optional<Volume> labels) {
  auto v = std::make_shared<const Volume>(std::move(volume));
  std::shared_ptr<const Volume> l;
  if (labels) l = std::make_shared<const Volume>(std::move(*labels));
  return std::make_shared<DataSource>(std::move(id), std::move(v), std::move(l));
}

namespace {
Scene baseScene(int width, int height) {
  Scene s;
  s.render.width = width;
  s.render.height = height;
  s.render.stepMm = 1.0;
  s.render.opacityUnitMm = 1.0;
  return s;
}
glm::vec3 palette(int i) {
  static const glm::vec3 p[] = {{0.9f, 0.3f, 0.25f},  {0.25f, 0.45f, 0.95f}, {0.3f, 0.85f, 0.35f},
                                {0.95f, 0.8f, 0.2f},  {0.8f, 0.35f, 0.9f},   {0.2f, 0.85f, 0.85f},
                                {0.95f, 0.55f, 0.2f}, {0.7f, 0.7f, 0.7f}};
  return p[i % 8];
}
}  // namespace

Scene singleObjectScene(VoxelType type, int size, int width, int height) {
  Scene s = baseScene(width, height);
  const glm::ivec3 dims(size);
  s.sources.push_back(makeSource("ball", makeBall(dims, dvec3(1.0), 0.35 * size, 200.0, 0.0, 2.0, type)));
  VObject o;
  o.id = "ball";
  o.source = s.sources.back();
  o.transfer = rampTransfer(50.0f, 150.0f, {1.0f, 0.8f, 0.6f}, 0.2f);
  s.objects.push_back(o);
  s.camera = framingCamera(dvec3(0.0), 0.5 * std::sqrt(3.0) * size);
  return s;
}

Scene overlappingPair(double overlapFraction, VoxelType type, int size, int width, int height) {
  if (!(overlapFraction >= 0.0 && overlapFraction <= 1.0))
    throw ArgumentError("overlap fraction must be in [0, 1]");
  Scene s = baseScene(width, height);
  const glm::ivec3 dims(size);
  const double w = double(size);  // box width in mm (1 mm spacing)
  const double offset = w * (1.0 - overlapFraction);
  const char* names[] = {"left", "right"};
  for (int i = 0; i < 2; ++i) {
    s.sources.push_back(makeSource(names[i], makeBall(dims, dvec3(1.0), 0.4 * size, 200.0, 0.0, 3.0, type)));
    VObject o;
    o.id = names[i];
    o.source = s.sources.back();
    o.transfer = rampTransfer(40.0f, 160.0f, palette(i), 0.15f);
    o.worldFromObject = translation({(i == 0 ? -0.5 : 0.5) * offset, 0.0, 0.0});
    s.objects.push_back(o);
  }
  const double hx = 0.5 * (offset + w), h = 0.5 * w;
  s.camera = framingCamera(dvec3(0.0), std::sqrt(hx * hx + 2.0 * h * h));
  return s;
}

Scene manyObjects(int n, VoxelType type, int size, int width, int height) {
  if (n <= 0) throw ArgumentError("manyObjects needs n > 0");
  Scene s = baseScene(width, height);
  const glm::ivec3 dims(size);
  s.sources.push_back(makeSource("ball", makeBall(dims, dvec3(1.0), 0.38 * size, 200.0, 0.0, 3.0, type)));
  s.sources.push_back(makeSource("blob", makeGradientBlob(dims, dvec3(1.0), 200.0, type)));
  const int cols = int(std::ceil(std::sqrt(double(n))));
  const int rows = (n + cols - 1) / cols;
  const double pitch = 0.75 * size;  // neighbours overlap by a quarter of the box
  for (int i = 0; i < n; ++i) {
    const int cx = i % cols, cz = i / cols;
    VObject o;
    o.id = "object" + std::to_string(i);
    o.source = s.sources[std::size_t(i % 2)];
    o.transfer = rampTransfer(50.0f, 170.0f, palette(i), 0.12f);
    const dvec3 jitter =
        0.1 * size * dvec3(hashNoise(i, 0, 0, 7), hashNoise(i, 1, 0, 7), hashNoise(i, 2, 0, 7));
    const dvec3 pos = dvec3((cx - 0.5 * (cols - 1)) * pitch, 0.0, (0.5 * (rows - 1) - cz) * pitch) + jitter;
    const dvec3 axis(hashNoise(i, 3, 0, 7), hashNoise(i, 4, 0, 7), 1.0 + hashNoise(i, 5, 0, 7));
    o.worldFromObject = translation(pos) * rotation(axis, 90.0 * hashNoise(i, 6, 0, 7));
    s.objects.push_back(o);
  }
  const double hx = 0.5 * ((cols - 1) * pitch + size), hz = 0.5 * ((rows - 1) * pitch + size);
  s.camera = framingCamera(dvec3(0.0), std::sqrt(hx * hx + hz * hz + 0.25 * size * size) + 0.1 * size);
  return s;
}

Scene torsoScene(glm::ivec3 dims, dvec3 spacing, int width, int height) {
  Scene s = baseScene(width, height);
  s.sources.push_back(makeSource("torso", makeTorsoCt(dims, spacing), makeTorsoLabels(dims, spacing)));
  VObject o;
  o.id = "torso";
  o.source = s.sources.back();
  o.transfer = TransferFunction({{-200.0f, {0.85f, 0.6f, 0.5f}, 0.0f}, {40.0f, {0.85f, 0.6f, 0.5f}, 0.004f}});
  const auto region = [](int label, TransferFunction tf, Material m) {
    return Region{label, std::move(tf), m};
  };
  Material shiny;
  shiny.specular = 0.5f;
  o.regions.push_back(
      region(kTorsoLung,
             TransferFunction({{-900.0f, {0.6f, 0.7f, 0.9f}, 0.0f}, {-700.0f, {0.6f, 0.7f, 0.9f}, 0.01f}}),
             Material{}));
  o.regions.push_back(region(kTorsoBone, rampTransfer(200.0f, 600.0f, {1.0f, 0.97f, 0.9f}, 0.6f), shiny));
  o.regions.push_back(region(kTorsoHeart, rampTransfer(20.0f, 250.0f, {0.9f, 0.2f, 0.2f}, 0.15f), shiny));
  o.regions.push_back(region(kTorsoLiver, rampTransfer(20.0f, 60.0f, {0.6f, 0.3f, 0.2f}, 0.08f), Material{}));
  o.regions.push_back(region(kTorsoKidney, rampTransfer(0.0f, 30.0f, {0.95f, 0.6f, 0.2f}, 0.2f), Material{}));
  o.regions.push_back(region(kTorsoVessel, rampTransfer(100.0f, 200.0f, {0.95f, 0.15f, 0.15f}, 0.4f), shiny));
  s.objects.push_back(o);
  const dvec3 e = dvec3(dims) * spacing;
  s.camera = framingCamera(dvec3(0.0), 0.5 * glm::length(dvec3(e.x, 0.0, e.z)) + 0.1 * e.y);
  s.background = {0.05f, 0.05f, 0.08f, 1.0f};
  return s;
}

}  // namespace vobj::render::synth
