#include "vobj/render/accel/visibility.h"

#include <algorithm>
#include <bit>
#include <cmath>

#include "vobj/core/parallel.h"

namespace vobj::render {

AlphaRangeTest::AlphaRangeTest(const TransferTable& t) {
  transparent_ = t.fullyTransparent() || t.size() < 2;
  if (transparent_) return;
  const int size = t.size();
  const float lo = t.domainLo(), hi = t.domainHi();
  buckets_ = size - 1;
  lo_ = lo;
  hi_ = hi;
  // lookup() clamps: every value below the domain returns entry 0, every value above the last
  // entry, exactly; maxAlpha() would also count the neighbouring entry there.
  belowVisible_ = t.lookup(-INFINITY).a > 0.0f;
  aboveVisible_ = t.lookup(INFINITY).a > 0.0f;
  scale_ = float(size - 1) / (hi - lo);
  prefix_.assign(std::size_t(buckets_) + 1, 0);
  for (int b = 0; b < buckets_; ++b) {
    // Entry values as the table computes them; maxAlpha covers what lookup() interpolates there.
    const float va = lo + (hi - lo) * float(b) / float(size - 1);
    const float vb = lo + (hi - lo) * float(b + 1) / float(size - 1);
    prefix_[std::size_t(b) + 1] = prefix_[std::size_t(b)] + (t.maxAlpha(va, vb) > 0.0f ? 1u : 0u);
  }
}

bool AlphaRangeTest::visible(float lo, float hi) const {
  if (transparent_) return false;
  if (std::isnan(lo) || std::isnan(hi)) return true;
  if (lo < lo_ && belowVisible_) return true;
  if (hi > hi_ && aboveVisible_) return true;
  lo = std::max(lo, lo_);
  hi = std::min(hi, hi_);
  if (lo > hi) return false;
  const float last = float(buckets_ - 1);
  const float a = std::clamp(std::floor((lo - lo_) * scale_) - 1.0f, 0.0f, last);
  const float b = std::clamp(std::floor((hi - lo_) * scale_) + 1.0f, 0.0f, last);
  const int ia = int(a), ib = int(b);
  if (ib < ia) return prefix_[std::size_t(ia) + 1] - prefix_[std::size_t(ia)] > 0;
  return prefix_[std::size_t(ib) + 1] - prefix_[std::size_t(ia)] > 0;
}

namespace {

// Physical range of stored values in [lo, hi]: trilinear interpolation of values in [lo, hi] may
// round a few ulps outside, so pad, then map with the same float operations classifyShade() uses
// (monotone, so bounds stay bounds).
void physicalRange(float slope, float icpt, float lo, float hi, float& a, float& b) {
  const float pad = (std::fabs(lo) + std::fabs(hi)) * 1e-6f + 1e-30f;
  const float l = lo - pad, h = hi + pad;
  a = l * slope + icpt;
  b = h * slope + icpt;
  if (a > b) std::swap(a, b);
}

}  // namespace

bool ObjectVisibility::storedRangeVisible(float lo, float hi) const {
  float a, b;
  physicalRange(rescaleSlope, rescaleIntercept, lo, hi, a, b);
  for (const AlphaRangeTest& t : regionTests)
    if (t.visible(a, b)) return true;
  return false;
}

namespace {

// ObjectVisibility::coarse from the brick level up to one node (each node the OR of its children).
void buildCoarseLevels(ObjectVisibility& v) {
  v.coarse.clear();
  v.coarseStrides.clear();
  glm::ivec3 cn = v.brickNodes;
  while (cn.x > 1 || cn.y > 1 || cn.z > 1) {
    // The level below (read before coarse grows, which may move its elements).
    const std::vector<std::uint8_t>* child = v.coarse.empty() ? &v.visible.back() : &v.coarse.back();
    const glm::ivec3 pn = (cn + 1) / 2;
    std::vector<std::uint8_t> pv(std::size_t(pn.x) * std::size_t(pn.y) * std::size_t(pn.z), 0);
    for (int z = 0; z < cn.z; ++z)
      for (int y = 0; y < cn.y; ++y)
        for (int x = 0; x < cn.x; ++x)
          pv[std::size_t(x / 2) + std::size_t(pn.x) * (std::size_t(y / 2) + std::size_t(pn.y) * std::size_t(z / 2))] |=
              (*child)[std::size_t(x) + std::size_t(cn.x) * (std::size_t(y) + std::size_t(cn.y) * std::size_t(z))];
    v.coarse.push_back(std::move(pv));
    v.coarseStrides.emplace_back(pn.x, pn.x * pn.y);
    cn = pn;
  }
}

// Leaves a sample's reads reach beyond its own leaf: ceil(ceil(reach) / leaf size).
int dilationLeaves(float reachVoxels, int leafCells) {
  const double r = std::ceil(std::min(double(reachVoxels), 1e6));
  return int(std::ceil(r / double(leafCells)));
}

// Per node, the hull of the ranges of the nodes within `radius` along each axis (a box): NaN
// (non-finite data) spreads like a range.
void dilateRanges(std::vector<float>& lo, std::vector<float>& hi, const glm::ivec3& n, int radius) {
  if (radius <= 0) return;
  const auto pass = [&](int axis) {
    const int len = n[axis];
    const glm::ivec3 stride(1, n.x, n.x * n.y);
    std::vector<float> srcLo(lo), srcHi(hi);
    for (int z = 0; z < n.z; ++z)
      for (int y = 0; y < n.y; ++y)
        for (int x = 0; x < n.x; ++x) {
          const glm::ivec3 c(x, y, z);
          const std::size_t i = std::size_t(x) + std::size_t(n.x) * (std::size_t(y) + std::size_t(n.y) * std::size_t(z));
          float l = srcLo[i], h = srcHi[i];
          for (int d = std::max(0, c[axis] - radius); d <= std::min(len - 1, c[axis] + radius); ++d) {
            const std::size_t j = i + std::size_t((d - c[axis]) * stride[axis]);
            if (std::isnan(srcLo[j]) || std::isnan(l)) {
              l = h = NAN;
              break;
            }
            l = std::min(l, srcLo[j]);
            h = std::max(h, srcHi[j]);
          }
          lo[i] = l;
          hi[i] = h;
        }
  };
  for (int axis = 0; axis < 3; ++axis) pass(axis);
}

// Regions a label bit of the octree can select (regionAt()), those that can show at all; bit 63
// stands for every label >= 63.
std::vector<std::vector<int>> regionsOfLabelBits(const PreparedObject& o,
                                                 const std::vector<AlphaRangeTest>& tests) {
  std::vector<std::vector<int>> regionsOfBit(64);
  for (int b = 0; b < 63; ++b)
    regionsOfBit[std::size_t(b)].push_back(
        std::size_t(b) < o.regionOfLabel.size() ? o.regionOfLabel[std::size_t(b)] : 0);
  std::vector<int>& high = regionsOfBit[63];
  high.push_back(0);
  for (std::size_t l = 63; l < o.regionOfLabel.size(); ++l) high.push_back(o.regionOfLabel[l]);
  for (auto& list : regionsOfBit) {
    std::sort(list.begin(), list.end());
    list.erase(std::unique(list.begin(), list.end()), list.end());
    std::erase_if(list, [&](int r) { return tests[std::size_t(r)].visible(-INFINITY, INFINITY) == false; });
  }
  return regionsOfBit;
}

// Whether the leaf at `leaf` (cells of L voxels) lies wholly outside one of the clip planes.
// Its sample positions lie in [c0 - 0.5, c0 + L + 0.5] (clamped border cells reach the box edge
// at -0.5 / n - 0.5); outside any one plane means outside the region.
bool leafClippedAway(const std::vector<glm::dvec4>& voxelClipPlanes, const glm::ivec3& leaf, int L) {
  const glm::dvec3 lo(leaf.x * L - 0.5, leaf.y * L - 0.5, leaf.z * L - 0.5), hi = lo + glm::dvec3(L + 1.0);
  for (const glm::dvec4& p : voxelClipPlanes) {
    double m = 0.0;
    for (int ax = 0; ax < 3; ++ax) m += p[ax] * (p[ax] > 0.0 ? lo[ax] : hi[ax]);
    if (m > p.w) return true;
  }
  return false;
}

// Each level above the leaves: a node is visible when any of its (up to 8) children is.
void propagateVisibility(ObjectVisibility& v, const MinMaxOctree& tree) {
  for (int l = 1; l < tree.levelCount(); ++l) {
    const MinMaxOctree::Level& c = tree.level(l - 1);
    const MinMaxOctree::Level& p = tree.level(l);
    const std::vector<std::uint8_t>& cv = v.visible[std::size_t(l - 1)];
    std::vector<std::uint8_t>& pv = v.visible[std::size_t(l)];
    parallelFor(0, p.nodes.z, [&](std::int64_t zi) {
      const int z = int(zi);
      for (int y = 0; y < p.nodes.y; ++y)
        for (int x = 0; x < p.nodes.x; ++x) {
          std::uint8_t any = 0;
          for (int dz = 0; dz < 2; ++dz)
            for (int dy = 0; dy < 2; ++dy)
              for (int dx = 0; dx < 2; ++dx) {
                const int cx = 2 * x + dx, cy = 2 * y + dy, cz = 2 * z + dz;
                if (cx < c.nodes.x && cy < c.nodes.y && cz < c.nodes.z) any |= cv[c.index(cx, cy, cz)];
              }
          pv[p.index(x, y, z)] = any;
        }
    });
  }
}

}  // namespace

ObjectVisibility computeVisibility(const PreparedObject& o, const MinMaxOctree& tree) {
  ObjectVisibility v;
  v.dims = tree.dims();
  v.leafShift = tree.leaves().shift;
  v.brickShift = tree.bricks().shift;
  v.leafNodes = tree.leaves().nodes;
  v.brickNodes = tree.bricks().nodes;
  v.visible.resize(std::size_t(tree.levelCount()));
  for (int l = 0; l < tree.levelCount(); ++l) v.visible[std::size_t(l)].assign(tree.level(l).count(), 0);
  for (int l = 0; l < tree.levelCount(); ++l)
    v.levelStrides.emplace_back(tree.level(l).nodes.x, tree.level(l).nodes.x * tree.level(l).nodes.y);
  // Leaf bytes are followed by 4 zero bytes: SIMD kernels load 4 bytes at a leaf (leafBits()).
  const auto padLeaves = [&v] { v.visible.front().resize(v.visible.front().size() + 4, 0); };
  if (o.fullyTransparent) {
    buildCoarseLevels(v);
    padLeaves();
    return v;
  }

  std::vector<AlphaRangeTest> tests;
  for (const PreparedRegion& r : o.regions) tests.emplace_back(r.table);
  v.rescaleSlope = o.rescaleSlope;
  v.rescaleIntercept = o.rescaleIntercept;
  // Unlabelled objects classify with region 0 only (PreparedObject::regionAt is not consulted).
  for (std::size_t r = 0; r < (o.labels ? tests.size() : std::size_t(1)); ++r)
    if (tests[r].visible(-INFINITY, INFINITY)) v.regionTests.push_back(tests[r]);
  const bool labelled = o.labels != nullptr && tree.hasLabels();
  const std::vector<std::vector<int>> regionsOfBit =
      labelled ? regionsOfLabelBits(o, tests) : std::vector<std::vector<int>>{};
  const float slope = o.rescaleSlope, icpt = o.rescaleIntercept;
  const auto physical = [&](float lo, float hi, float& a, float& b) { physicalRange(slope, icpt, lo, hi, a, b); };
  const MinMaxOctree::Level& leaves = tree.leaves();
  const int L = leaves.cellSize;
  std::vector<std::uint8_t>& out = v.visible.front();
  // A pre-integrated lookup interpolates its table's entries: its values reach to the entries around.
  const auto regionVisible = [&](std::size_t r, float lo, float hi) {
    if (o.preIntegrated && o.regions[r].preIntegrated) o.regions[r].preIntegrated->widen(lo, hi);
    return tests[r].visible(lo, hi);
  };
  // Pre-integration: a sample classifies the values on the straight ramp between its front and
  // back value, which its reconstruction passes within preIntegrationReach voxels of the sample
  // (intermediate values), so a leaf tests its own labels' regions over the value range of every
  // leaf within that reach.
  const std::vector<float>* leafLo = &leaves.lo;
  const std::vector<float>* leafHi = &leaves.hi;
  std::vector<float> dilatedLo, dilatedHi;
  if (o.preIntegrated) {
    const int radius = dilationLeaves(o.preIntegrationReach, L);
    dilatedLo = leaves.lo;
    dilatedHi = leaves.hi;
    dilateRanges(dilatedLo, dilatedHi, leaves.nodes, radius);
    leafLo = &dilatedLo;
    leafHi = &dilatedHi;
  }
  // A node's classification: its range (physical, NaN for non-finite data) against the regions
  // its labels select.
  const auto rangeVisible = [&](float lo, float hi, std::uint64_t labels) {
    float a, b;
    physical(lo, hi, a, b);
    if (std::isnan(lo)) a = b = NAN;
    if (!labelled) return regionVisible(0, a, b);
    for (std::uint64_t m = labels; m; m &= m - 1)
      for (const int r : regionsOfBit[std::size_t(std::countr_zero(m))])
        if (regionVisible(std::size_t(r), a, b)) return true;
    return false;
  };
  // Bricks first: a brick's range and labels hold those of each of its leaves and the test is
  // monotone in both, so the leaves of a brick that classifies invisible are invisible without a
  // test of their own (most leaves of a scene that shows a small part of its data). The brick's
  // range is widened by the most that physicalRange() pads a leaf's (2e-6 of the largest
  // magnitude), so that its padded range holds every leaf's padded range. Dilated leaf ranges
  // (pre-integration) are not within the bricks' ranges: then every leaf is tested.
  const MinMaxOctree::Level& bricks = tree.bricks();
  std::vector<std::uint8_t> brickMaybe(bricks.count(), 1);
  if (!o.preIntegrated)
    parallelFor(
        0, std::int64_t(bricks.count()),
        [&](std::int64_t b) {
          const std::size_t i = std::size_t(b);
          const float lo = bricks.lo[i], hi = bricks.hi[i];
          const float widen = 2e-6f * std::max(std::fabs(lo), std::fabs(hi));
          brickMaybe[i] = rangeVisible(lo - widen, hi + widen, labelled ? bricks.labels[i] : 0) ? 1 : 0;
        },
        0, 256);
  const int leafToBrick = bricks.shift - leaves.shift;
  parallelFor(0, std::int64_t(leaves.nodes.z) * leaves.nodes.y, [&](std::int64_t row) {
    const int ly = int(row % leaves.nodes.y), lz = int(row / leaves.nodes.y);
    const std::size_t brickRow = bricks.index(0, ly >> leafToBrick, lz >> leafToBrick);
    for (int lx = 0; lx < leaves.nodes.x; ++lx) {
      const std::size_t i = leaves.index(lx, ly, lz);
      if (!brickMaybe[brickRow + std::size_t(lx >> leafToBrick)]) {
        out[i] = 0;
        continue;
      }
      bool vis = rangeVisible((*leafLo)[i], (*leafHi)[i], labelled ? leaves.labels[i] : 0);
      if (vis && leafClippedAway(o.voxelClipPlanes, glm::ivec3(lx, ly, lz), L)) vis = false;
      out[i] = vis ? 1 : 0;
    }
  });
  propagateVisibility(v, tree);
  for (auto x : v.visible.front()) v.visibleLeaves += x;
  for (auto x : v.visible.back()) v.visibleBricks += x;
  buildCoarseLevels(v);
  padLeaves();
  return v;
}

std::shared_ptr<const ObjectVisibility> VisibilityCache::get(const PreparedObject& o, const MinMaxOctree& tree,
                                                             double stepMm, double opacityUnitMm) {
  Key key;
  key.tree = tree.serial();
  std::vector<double>& k = key.values;
  const VObject& obj = *o.object;
  const auto addTf = [&](const TransferFunction& tf) {
    k.push_back(double(tf.points().size()));
    for (const TransferPoint& p : tf.points()) k.insert(k.end(), {p.value, p.alpha});
  };
  k.insert(k.end(), {stepMm, opacityUnitMm, double(o.rescaleSlope), double(o.rescaleIntercept), o.labels ? 1.0 : 0.0,
                     o.preIntegrated ? double(dilationLeaves(o.preIntegrationReach, tree.leaves().cellSize)) : -1.0});
  addTf(obj.transfer);
  k.push_back(double(obj.regions.size()));
  for (const Region& r : obj.regions) {
    k.push_back(double(r.label));
    addTf(r.transfer);
  }
  k.push_back(double(o.voxelClipPlanes.size()));
  for (const glm::dvec4& p : o.voxelClipPlanes) k.insert(k.end(), {p.x, p.y, p.z, p.w});

  std::unique_lock<std::mutex> lock(mutex_);
  auto it = entries_.find(key);
  if (it != entries_.end()) {
    it->second.second = ++tick_;
    return it->second.first;
  }
  lock.unlock();
  auto vis = std::make_shared<const ObjectVisibility>(computeVisibility(o, tree));
  lock.lock();
  ++builds_;
  if (entries_.size() >= capacity_) {
    auto oldest = entries_.begin();
    for (auto e = entries_.begin(); e != entries_.end(); ++e)
      if (e->second.second < oldest->second.second) oldest = e;
    entries_.erase(oldest);
  }
  entries_[std::move(key)] = {vis, ++tick_};
  return vis;
}

std::uint64_t VisibilityCache::buildCount() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return builds_;
}

void VisibilityCache::clear() {
  std::lock_guard<std::mutex> lock(mutex_);
  entries_.clear();
}

}  // namespace vobj::render
