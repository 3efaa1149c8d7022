#pragma once
// The Pareto front of (time, error) points, both to be made small: a point is on the front when
// no other point is at least as fast and at least as accurate and better in one of the two.
// `vobj bench accuracy` marks it; tests/apps/test_pareto.cpp holds it to hand-made sets.
#include <cmath>
#include <cstddef>
#include <vector>

namespace vobj::apps {

struct TimeError {
  double time = 0.0;
  double error = 0.0;
};

// front[i] is true when points[i] is on the front. Equal points are all on it (neither dominates);
// a point with a non-finite time or error is never on it and dominates nothing.
inline std::vector<bool> paretoFront(const std::vector<TimeError>& points) {
  const auto finite = [](const TimeError& p) { return std::isfinite(p.time) && std::isfinite(p.error); };
  std::vector<bool> front(points.size(), false);
  for (std::size_t i = 0; i < points.size(); ++i) {
    const TimeError& a = points[i];
    if (!finite(a)) continue;
    bool dominated = false;
    for (std::size_t j = 0; j < points.size() && !dominated; ++j) {
      const TimeError& b = points[j];
      dominated = j != i && finite(b) && b.time <= a.time && b.error <= a.error &&
                  (b.time < a.time || b.error < a.error);
    }
    front[i] = !dominated;
  }
  return front;
}

}  // namespace vobj::apps
