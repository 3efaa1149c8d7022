#include <gtest/gtest.h>

#include <atomic>
#include <stdexcept>
#include <vector>

#include "vobj/core/parallel.h"

using namespace vobj;

TEST(Parallel, VisitsEveryIndexExactlyOnce) {
  std::vector<std::atomic<int>> hits(1000);
  parallelFor(0, 1000, [&](std::int64_t i) { hits[std::size_t(i)]++; }, 2, 7);
  for (auto& h : hits) EXPECT_EQ(h.load(), 1);
}

TEST(Parallel, RethrowsTheWorkersException) {
  EXPECT_THROW(parallelFor(0, 100, [](std::int64_t i) {
                 if (i == 42) throw std::runtime_error("boom");
               }, 2),
               std::runtime_error);
}

TEST(Parallel, EmptyRangeDoesNothing) {
  int calls = 0;
  parallelFor(5, 5, [&](std::int64_t) { ++calls; });
  EXPECT_EQ(calls, 0);
}
