#include "vobj/render/segmentation.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace vobj::render {

namespace {

inline bool insideBox(const ObjectRay& r, double stepMm, std::int64_t k, const glm::ivec3& c0, const glm::ivec3& c1,
                      const glm::ivec3& n) {
  const glm::ivec3 c = cellOf(samplePosition(r, k, stepMm), n);
  return c.x >= c0.x && c.y >= c0.y && c.z >= c0.z && c.x <= c1.x && c.y <= c1.y && c.z <= c1.z;
}

}  // namespace

std::int64_t exitSample(const ObjectRay& r, double stepMm, std::int64_t k, std::int64_t kEnd, const glm::ivec3& c0,
                        const glm::ivec3& c1, const glm::ivec3& n) {
  double tExit = std::numeric_limits<double>::infinity();
  for (int a = 0; a < 3; ++a) {
    const double d = r.direction[a], o = r.origin[a];
    if (d > 0.0 && c1[a] < n[a] - 1) tExit = std::min(tExit, (double(c1[a]) + 1.0 - o) / d);
    if (d < 0.0 && c0[a] > 0) tExit = std::min(tExit, (double(c0[a]) - o) / d);
  }
  if (!(tExit < double(kEnd + 1) * stepMm)) return kEnd + 1;
  std::int64_t e = std::clamp(std::int64_t(std::floor(tExit / stepMm)), k + 1, kEnd + 1);
  if (e <= kEnd && insideBox(r, stepMm, e, c0, c1, n)) {
    while (e <= kEnd && insideBox(r, stepMm, e, c0, c1, n)) ++e;
  } else {
    while (e - 1 > k && !insideBox(r, stepMm, e - 1, c0, c1, n)) --e;
  }
  return e;
}

std::int64_t entrySampleBackward(const ObjectRay& r, double stepMm, std::int64_t k, std::int64_t kBegin,
                                 const glm::ivec3& c0, const glm::ivec3& c1, const glm::ivec3& n) {
  double tEnter = -std::numeric_limits<double>::infinity();
  for (int a = 0; a < 3; ++a) {
    const double d = r.direction[a], o = r.origin[a];
    if (d > 0.0 && c0[a] > 0) tEnter = std::max(tEnter, (double(c0[a]) - o) / d);
    if (d < 0.0 && c1[a] < n[a] - 1) tEnter = std::max(tEnter, (double(c1[a]) + 1.0 - o) / d);
  }
  if (!(tEnter > double(kBegin - 1) * stepMm)) return kBegin - 1;
  std::int64_t e = std::clamp(std::int64_t(std::ceil(tEnter / stepMm)), kBegin - 1, k - 1);
  if (e >= kBegin && insideBox(r, stepMm, e, c0, c1, n)) {
    while (e >= kBegin && insideBox(r, stepMm, e, c0, c1, n)) --e;
  } else {
    while (e + 1 < k && !insideBox(r, stepMm, e + 1, c0, c1, n)) ++e;
  }
  return e;
}

namespace {

// Level and node of the largest invisible node holding cell c, or level -1 when c's leaf is visible.
// Invisibility is closed downwards (a node is visible when any child is), so a visible leaf means
// no invisible ancestor: tested first, it ends the walk in one lookup.
inline int invisibleLevel(const ObjectVisibility& vis, const glm::ivec3& c, glm::ivec3& c0, glm::ivec3& c1) {
  if (vis.leafVisible(c)) return -1;
  for (int l = int(vis.visible.size()) - 1; l >= 0; --l) {
    const int shift = vis.leafShift + l;
    const glm::ivec3 node = c >> shift;
    const glm::ivec2 st = vis.levelStrides[std::size_t(l)];
    const std::size_t idx = std::size_t(node.x) + std::size_t(st.x) * std::size_t(node.y) + std::size_t(st.y) * std::size_t(node.z);
    if (!vis.visible[std::size_t(l)][idx]) {
      c0 = node << shift;
      c1 = glm::min(c0 + glm::ivec3((1 << shift) - 1), vis.dims - 1);
      return l;
    }
  }
  return -1;
}

}  // namespace

bool visibleInterval(const ObjectRay& r, double stepMm, const ObjectVisibility& vis, std::int64_t& kFirst,
                     std::int64_t& kLast, std::uint64_t* nodesSkipped) {
  std::uint64_t skipped = 0;
  glm::ivec3 c0, c1;
  std::int64_t a = r.kFirst;
  bool found = false;
  while (a <= r.kLast) {
    const glm::ivec3 c = cellOf(samplePosition(r, a, stepMm), vis.dims);
    if (invisibleLevel(vis, c, c0, c1) < 0) {
      found = true;
      break;
    }
    ++skipped;
    a = exitSample(r, stepMm, a, r.kLast, c0, c1, vis.dims);
  }
  if (!found) {
    if (nodesSkipped) *nodesSkipped += skipped;
    return false;
  }
  std::int64_t b = r.kLast;
  while (b > a) {
    const glm::ivec3 c = cellOf(samplePosition(r, b, stepMm), vis.dims);
    if (invisibleLevel(vis, c, c0, c1) < 0) break;
    ++skipped;
    b = entrySampleBackward(r, stepMm, b, a, c0, c1, vis.dims);
  }
  if (nodesSkipped) *nodesSkipped += skipped;
  kFirst = a;
  kLast = std::max(a, b);
  return true;
}

void segmentRay(const std::vector<std::int64_t>& kFirst, const std::vector<std::int64_t>& kLast,
                std::vector<RaySegment>& out, std::vector<std::uint16_t>& activePool) {
  const std::size_t n = kFirst.size();
  int nonEmpty = 0, only = -1;
  for (std::size_t i = 0; i < n; ++i)
    if (kFirst[i] <= kLast[i]) {
      ++nonEmpty;
      only = int(i);
    }
  if (nonEmpty == 0) return;
  if (nonEmpty == 1) {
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
    if (count == 1) {
      activePool.pop_back();
      s.object = last;
    } else {
      s.activeCount = std::uint32_t(count);
    }
    out.push_back(s);
  }
}

}  // namespace vobj::render
