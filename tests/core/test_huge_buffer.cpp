#include <gtest/gtest.h>

#include <cstdint>

#include "vobj/core/huge_buffer.h"

using vobj::HugeBuffer;

// Storage of the requested size on a 2 MiB boundary, writable end to end, freed on reset.
TEST(HugeBuffer, SizeAlignmentAndReset) {
  HugeBuffer<std::int16_t> empty;
  EXPECT_TRUE(empty.empty());
  EXPECT_EQ(empty.data(), nullptr);

  for (const std::size_t n : {std::size_t(1), std::size_t(1000), (std::size_t(3) << 20) + 7}) {
    HugeBuffer<std::int16_t> b(n);
    ASSERT_NE(b.data(), nullptr);
    EXPECT_EQ(b.size(), n);
    EXPECT_FALSE(b.empty());
    EXPECT_EQ(reinterpret_cast<std::uintptr_t>(b.data()) % (std::uintptr_t(2) << 20), 0u);
    for (std::size_t i = 0; i < n; ++i) b[i] = std::int16_t(i * 7);
    std::int64_t sum = 0;
    for (std::size_t i = 0; i < n; ++i) sum += b[i] == std::int16_t(i * 7);
    EXPECT_EQ(sum, std::int64_t(n));
    b.reset();
    EXPECT_TRUE(b.empty());
    EXPECT_EQ(b.data(), nullptr);
  }
  HugeBuffer<std::byte> moved(16);
  moved[15] = std::byte{9};
  HugeBuffer<std::byte> other = std::move(moved);
  EXPECT_EQ(other.size(), 16u);
  EXPECT_EQ(other[15], std::byte{9});
  EXPECT_TRUE(moved.empty());  // NOLINT(bugprone-use-after-move): the moved-from state is specified
  EXPECT_EQ(moved.data(), nullptr);
}
