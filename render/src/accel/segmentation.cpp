#include "vobj/render/accel/segmentation.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace vobj::render {

namespace {

// One ray against cell boxes of a grid of n cells: the ray's constants (inverse direction
// included) and two ways past a box holding sample k. exit() / entryBackward() find the box's
// boundary sample (exitSample(), entrySampleBackward(): an analytic estimate, corrected on the
// actual sample positions); provenExit() / provenEntryBackward() skip the samples an error bound
// proves inside the box, without computing one of them.
struct RayBox {
  const ObjectRay& r;
  double step, invStep;
  glm::dvec3 o, d, inv;
  glm::ivec3 n;
  // A sample whose exact position (o + d k step) lies at least `margin` cells inside a node's box
  // is inside it as samplePosition() computes it: that rounds t to float, d t and the sum, off by
  // at most (|o| + 3 |d t|) 2^-24 per axis; the margin is 4 mag 2^-24 (mag = max |o| + max |d| *
  // the ray's last t), at least 1/256 cell.
  double margin = 1.0 / 256.0;

  RayBox(const ObjectRay& ray, double stepMm, const glm::ivec3& dims)
      : r(ray), step(stepMm), invStep(1.0 / stepMm), n(dims) {
    for (int a = 0; a < 3; ++a) {
      o[a] = r.origin[a];
      d[a] = r.direction[a];
      inv[a] = d[a] != 0.0 ? 1.0 / d[a] : 0.0;
    }
    const double tMax = std::max(std::abs(double(r.kFirst)), std::abs(double(r.kLast) + 1.0)) * step;
    const double mag = std::max({std::abs(o.x), std::abs(o.y), std::abs(o.z)}) +
                       std::max({std::abs(d.x), std::abs(d.y), std::abs(d.z)}) * tMax;
    margin = std::max(margin, 4.0 * mag * 0x1p-24);
  }

  glm::ivec3 cell(std::int64_t k) const { return cellOf(samplePosition(r, k, step), n); }
  static bool in(const glm::ivec3& c, const glm::ivec3& c0, const glm::ivec3& c1) {
    return c.x >= c0.x && c.y >= c0.y && c.z >= c0.z && c.x <= c1.x && c.y <= c1.y && c.z <= c1.z;
  }

  // provenExit() / provenEntryBackward(): no proof.
  static constexpr std::int64_t kNoProof = std::numeric_limits<std::int64_t>::min();

  // Where the exact ray enters and leaves the box [c0, c1] shrunk by `margin` (faces on the grid's
  // edge left out: the cells there clamp, so they bound nothing).
  void shrunkBox(const glm::ivec3& c0, const glm::ivec3& c1, double& tEnter, double& tExit) const {
    tEnter = -std::numeric_limits<double>::infinity();
    tExit = std::numeric_limits<double>::infinity();
    for (int a = 0; a < 3; ++a) {
      const double lo = double(c0[a]) + margin, hi = double(c1[a]) + 1.0 - margin;
      const bool loFace = c0[a] > 0, hiFace = c1[a] < n[a] - 1;
      if (d[a] > 0.0) {
        if (loFace) tEnter = std::max(tEnter, (lo - o[a]) * inv[a]);
        if (hiFace) tExit = std::min(tExit, (hi - o[a]) * inv[a]);
      } else if (d[a] < 0.0) {
        if (hiFace) tEnter = std::max(tEnter, (hi - o[a]) * inv[a]);
        if (loFace) tExit = std::min(tExit, (lo - o[a]) * inv[a]);
      }
    }
  }

  // The first sample after k not proven to lie in the box [c0, c1] of the node holding sample k,
  // or kNoProof when not even sample k + 1 is (the verified exit() decides then). Proof: samples
  // k + 1 .. e - 1 lie between the entry and the exit of the box shrunk by `margin`, which holds
  // them whatever their rounding; faces on the grid's edge do not bound (cells clamp there).
  std::int64_t provenExit(std::int64_t k, std::int64_t kEnd, const glm::ivec3& c0, const glm::ivec3& c1) const {
    double tEnter, tExit;
    shrunkBox(c0, c1, tEnter, tExit);
    if (!(double(k + 1) * step >= tEnter)) return kNoProof;
    if (!(tExit < double(kEnd + 1) * step)) return kEnd + 1;
    const std::int64_t e = std::int64_t(std::floor(tExit * invStep)) + 1;
    return e > k + 1 ? std::min(e, kEnd + 1) : kNoProof;
  }
  // The mirror of provenExit() towards smaller k: the last sample before k not proven inside, or
  // kNoProof.
  std::int64_t provenEntryBackward(std::int64_t k, std::int64_t kBegin, const glm::ivec3& c0, const glm::ivec3& c1) const {
    double tEnter, tExit;
    shrunkBox(c0, c1, tEnter, tExit);
    if (!(double(k - 1) * step <= tExit)) return kNoProof;
    if (!(tEnter > double(kBegin - 1) * step)) return kBegin - 1;
    const std::int64_t e = std::int64_t(std::ceil(tEnter * invStep)) - 1;
    return e < k - 1 ? std::max(e, kBegin - 1) : kNoProof;
  }

  // exitSample(); `ce` receives the cell of the returned sample when it is <= kEnd.
  std::int64_t exit(std::int64_t k, std::int64_t kEnd, const glm::ivec3& c0, const glm::ivec3& c1, glm::ivec3& ce) const {
    double tExit = std::numeric_limits<double>::infinity();
    for (int a = 0; a < 3; ++a) {
      if (d[a] > 0.0 && c1[a] < n[a] - 1) tExit = std::min(tExit, (double(c1[a]) + 1.0 - o[a]) * inv[a]);
      if (d[a] < 0.0 && c0[a] > 0) tExit = std::min(tExit, (double(c0[a]) - o[a]) * inv[a]);
    }
    if (!(tExit < double(kEnd + 1) * step)) return kEnd + 1;
    std::int64_t e = std::clamp(std::int64_t(std::floor(tExit * invStep)), k + 1, kEnd + 1);
    if (e <= kEnd && in(ce = cell(e), c0, c1)) {
      do ++e;
      while (e <= kEnd && in(ce = cell(e), c0, c1));
    } else {
      // ce: the cell of e (outside) when e <= kEnd; walk back while e - 1 is outside too.
      glm::ivec3 cb;
      while (e - 1 > k && !in(cb = cell(e - 1), c0, c1)) {
        --e;
        ce = cb;
      }
    }
    return e;
  }

  // entrySampleBackward(); `ce` receives the cell of the returned sample when it is >= kBegin.
  std::int64_t entryBackward(std::int64_t k, std::int64_t kBegin, const glm::ivec3& c0, const glm::ivec3& c1,
                             glm::ivec3& ce) const {
    double tEnter = -std::numeric_limits<double>::infinity();
    for (int a = 0; a < 3; ++a) {
      if (d[a] > 0.0 && c0[a] > 0) tEnter = std::max(tEnter, (double(c0[a]) - o[a]) * inv[a]);
      if (d[a] < 0.0 && c1[a] < n[a] - 1) tEnter = std::max(tEnter, (double(c1[a]) + 1.0 - o[a]) * inv[a]);
    }
    if (!(tEnter > double(kBegin - 1) * step)) return kBegin - 1;
    std::int64_t e = std::clamp(std::int64_t(std::ceil(tEnter * invStep)), kBegin - 1, k - 1);
    if (e >= kBegin && in(ce = cell(e), c0, c1)) {
      do --e;
      while (e >= kBegin && in(ce = cell(e), c0, c1));
    } else {
      glm::ivec3 cb;
      while (e + 1 < k && !in(cb = cell(e + 1), c0, c1)) {
        ++e;
        ce = cb;
      }
    }
    return e;
  }
};

// The segmentation's walk over a visibility octree: RayBox plus the search for the largest
// invisible node holding a cell.
struct Walk : RayBox {
  const ObjectVisibility& vis;
  int levels;  // tree levels (leaves .. bricks), then vis.coarse

  Walk(const ObjectRay& ray, double stepMm, const ObjectVisibility& v)
      : RayBox(ray, stepMm, v.dims), vis(v), levels(int(v.visible.size())) {}

  // Whether level l's node holding cell c is visible (l counts the tree levels, then vis.coarse).
  bool visibleAt(int l, const glm::ivec3& c) const {
    const int shift = vis.leafShift + l;
    const glm::ivec3 node = c >> shift;
    const bool tree = l < levels;
    const glm::ivec2 st = tree ? vis.levelStrides[std::size_t(l)] : vis.coarseStrides[std::size_t(l - levels)];
    const std::size_t idx = std::size_t(node.x) + std::size_t(st.x) * std::size_t(node.y) + std::size_t(st.y) * std::size_t(node.z);
    return (tree ? vis.visible[std::size_t(l)][idx] : vis.coarse[std::size_t(l - levels)][idx]) != 0;
  }

  // Level of the largest invisible node holding cell c and its cell box [c0, c1], or -1 when c's
  // leaf is visible. A node is visible when any child is, so along c's ancestors the invisible
  // ones are the leaf up to some level: searched from `hint` (the previous jump's level), up while
  // the parent is invisible, down while the node is visible.
  int largestInvisible(const glm::ivec3& c, int hint, glm::ivec3& c0, glm::ivec3& c1) const {
    if (vis.leafVisible(c)) return -1;
    const int top = levels + int(vis.coarse.size()) - 1;
    int l = std::clamp(hint, 0, top);
    if (!visibleAt(l, c)) {
      while (l < top && !visibleAt(l + 1, c)) ++l;
    } else {
      do --l;
      while (l > 0 && visibleAt(l, c));
    }
    const int shift = vis.leafShift + l;
    c0 = (c >> shift) << shift;
    c1 = glm::min(c0 + glm::ivec3((1 << shift) - 1), n - 1);
    return l;
  }
};

}  // namespace

std::int64_t exitSample(const ObjectRay& r, double stepMm, std::int64_t k, std::int64_t kEnd, const glm::ivec3& c0,
                        const glm::ivec3& c1, const glm::ivec3& n) {
  glm::ivec3 ce;
  return RayBox(r, stepMm, n).exit(k, kEnd, c0, c1, ce);
}

std::int64_t entrySampleBackward(const ObjectRay& r, double stepMm, std::int64_t k, std::int64_t kBegin,
                                 const glm::ivec3& c0, const glm::ivec3& c1, const glm::ivec3& n) {
  glm::ivec3 ce;
  return RayBox(r, stepMm, n).entryBackward(k, kBegin, c0, c1, ce);
}

bool visibleInterval(const ObjectRay& r, double stepMm, const ObjectVisibility& vis, std::int64_t& kFirst,
                     std::int64_t& kLast, std::uint64_t* nodesSkipped) {
  const Walk w(r, stepMm, vis);
  std::uint64_t skipped = 0;
  glm::ivec3 c0, c1;
  std::int64_t a = r.kFirst;
  bool found = false;
  int hint = 0;
  glm::ivec3 c = w.cell(a);
  while (a <= r.kLast) {
    const int l = w.largestInvisible(c, hint, c0, c1);
    if (l < 0) {
      found = true;
      break;
    }
    hint = l;
    ++skipped;
    const std::int64_t e = w.provenExit(a, r.kLast, c0, c1);
    if (e != RayBox::kNoProof) {
      a = e;
      if (a <= r.kLast) c = w.cell(a);
    } else {
      a = w.exit(a, r.kLast, c0, c1, c);
    }
  }
  if (!found) {
    if (nodesSkipped) *nodesSkipped += skipped;
    return false;
  }
  std::int64_t b = r.kLast;
  hint = 0;
  c = w.cell(b);
  while (b > a) {
    const int l = w.largestInvisible(c, hint, c0, c1);
    if (l < 0) break;
    hint = l;
    ++skipped;
    const std::int64_t e = w.provenEntryBackward(b, a, c0, c1);
    if (e != RayBox::kNoProof) {
      b = e;
      if (b > a) c = w.cell(b);
    } else {
      b = w.entryBackward(b, a, c0, c1, c);
    }
  }
  if (nodesSkipped) *nodesSkipped += skipped;
  kFirst = a;
  kLast = std::max(a, b);
  return true;
}

void segmentRay(const std::vector<std::int64_t>& kFirst, const std::vector<std::int64_t>& kLast,
                std::vector<RaySegment>& out, std::vector<std::uint16_t>& activePool,
                const std::vector<std::int64_t>* singles) {
  const std::size_t n = kFirst.size();
  int nonEmpty = 0, only = -1;
  for (std::size_t i = 0; i < n; ++i)
    if (kFirst[i] <= kLast[i]) {
      ++nonEmpty;
      only = int(i);
    }
  if (nonEmpty == 0) return;
  const bool anySingle = singles && !singles->empty();
  if (nonEmpty == 1 && !anySingle) {
    RaySegment s;
    s.kBegin = kFirst[std::size_t(only)];
    s.kEnd = kLast[std::size_t(only)];
    s.object = only;
    out.push_back(s);
    return;
  }
  // Boundaries: every interval start and one past every end, depth sorted.
  thread_local std::vector<std::int64_t> cuts;
  cuts.clear();
  for (std::size_t i = 0; i < n; ++i)
    if (kFirst[i] <= kLast[i]) {
      cuts.push_back(kFirst[i]);
      cuts.push_back(kLast[i] + 1);
    }
  if (anySingle)
    for (const std::int64_t k : *singles) {
      cuts.push_back(k);
      cuts.push_back(k + 1);
    }
  std::sort(cuts.begin(), cuts.end());
  cuts.erase(std::unique(cuts.begin(), cuts.end()), cuts.end());
  for (std::size_t c = 0; c + 1 < cuts.size(); ++c) {
    const std::int64_t b = cuts[c], e = cuts[c + 1] - 1;
    RaySegment s;
    s.kBegin = b;
    s.kEnd = e;
    s.activeBegin = std::uint32_t(activePool.size());
    int count = 0, last = -1;
    for (std::size_t i = 0; i < n; ++i)
      if (kFirst[i] <= b && kLast[i] >= e) {
        activePool.push_back(std::uint16_t(i));
        ++count;
        last = int(i);
      }
    if (count == 0) continue;  // empty segment: skipped entirely
    s.single = b == e && anySingle && std::find(singles->begin(), singles->end(), b) != singles->end();
    if (s.single) {
      s.activeCount = std::uint32_t(count);
    } else if (count == 1) {
      activePool.pop_back();
      s.object = last;
    } else {
      s.activeCount = std::uint32_t(count);
    }
    out.push_back(s);
  }
}

}  // namespace vobj::render
