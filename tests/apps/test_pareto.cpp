// The Pareto front of `vobj bench accuracy` (apps/pareto.h) on hand-made sets of points.
#include <cmath>
#include <limits>
#include <vector>

#include <gtest/gtest.h>

#include "pareto.h"

namespace {

using vobj::apps::paretoFront;
using vobj::apps::TimeError;

TEST(ParetoFront, KeepsTheUndominatedPoints) {
  // time, error: a staircase (0, 2, 4), two dominated points (1: slower and worse than 0;
  // 3: worse than 2 at the same time) and one that is only faster than nothing but more accurate
  // than every other (5).
  const std::vector<TimeError> pts = {{1.0, 0.5}, {2.0, 0.6}, {2.0, 0.2}, {2.0, 0.3}, {4.0, 0.1}, {9.0, 0.05}};
  const std::vector<bool> front = paretoFront(pts);
  EXPECT_EQ(front, (std::vector<bool>{true, false, true, false, true, true}));
}

TEST(ParetoFront, EqualPointsAreAllOnIt) {
  const std::vector<bool> front = paretoFront({{3.0, 0.2}, {3.0, 0.2}, {5.0, 0.3}});
  EXPECT_EQ(front, (std::vector<bool>{true, true, false}));
}

TEST(ParetoFront, SameErrorKeepsOnlyTheFastest) {
  const std::vector<bool> front = paretoFront({{4.0, 0.1}, {2.0, 0.1}, {3.0, 0.1}});
  EXPECT_EQ(front, (std::vector<bool>{false, true, false}));
}

TEST(ParetoFront, NonFinitePointsNeitherJoinNorDominate) {
  const double nan = std::numeric_limits<double>::quiet_NaN(), inf = std::numeric_limits<double>::infinity();
  // {0, 0} would dominate everything if non-finite values took part; NaN compares false both ways.
  const std::vector<bool> front = paretoFront({{nan, 0.0}, {0.0, nan}, {1.0, inf}, {2.0, 0.5}, {3.0, 0.4}});
  EXPECT_EQ(front, (std::vector<bool>{false, false, false, true, true}));
}

TEST(ParetoFront, EmptyAndSingle) {
  EXPECT_TRUE(paretoFront({}).empty());
  EXPECT_EQ(paretoFront({{7.0, 1.0}}), (std::vector<bool>{true}));
}

}  // namespace
