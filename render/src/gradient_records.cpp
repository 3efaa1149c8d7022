#include "vobj/render/gradient_records.h"

#include <algorithm>
#include <atomic>
#include <limits>
#include <string>

#include "vobj/core/parallel.h"

namespace vobj::render {

namespace {
std::atomic<std::size_t> gLiveBytes{0};
}

std::size_t GradientRecords::liveBytes() { return gLiveBytes.load(std::memory_order_relaxed); }

std::size_t GradientRecords::bytesFor(const BrickedVolume& bricked) {
  return (std::size_t(bricked.brickCount()) << (3 * bricked.brickShift())) * 8 + 16;
}

GradientRecords::~GradientRecords() { gLiveBytes.fetch_sub(byteSize(), std::memory_order_relaxed); }

GradientRecords::GradientRecords(GradientRecords&& o) noexcept
    : records_(std::move(o.records_)), unsignedValue_(o.unsignedValue_), reason_(std::move(o.reason_)) {}

GradientRecords::GradientRecords(const Volume& v, const BrickedVolume& bricked) {
  if (v.type() == VoxelType::Float32) {
    reason_ = "float voxels";
    return;
  }
  unsignedValue_ = v.type() == VoxelType::UInt16;
  const glm::ivec3 d = v.dims();
  const int b = bricked.brickSize();
  const std::size_t b3 = std::size_t(b) * b * b;
  // Uninitialised: the bricks are written in parallel, each record once (padding records of
  // border bricks as zeros), so the pages are first touched by the threads that fill them.
  const std::size_t count = std::size_t(bricked.brickCount()) * b3 * 4 + 8;  // + 16 bytes of padding
  records_ = HugeBuffer<std::int16_t>(count);
  std::fill(records_.data() + count - 8, records_.data() + count, std::int16_t(0));
  std::atomic<bool> fits{true};
  visitVoxelType(v.type(), [&](auto tag) {
    using T = decltype(tag);
    const T* src = reinterpret_cast<const T*>(v.rawBytes().data());
    const glm::ivec3 nb = bricked.bricks();
    parallelFor(0, bricked.brickCount(), [&](std::int64_t bi) {
      if (!fits.load(std::memory_order_relaxed)) return;
      const int bx = int(bi % nb.x), by = int((bi / nb.x) % nb.y), bz = int(bi / (std::int64_t(nb.x) * nb.y));
      bool ok = true;
      constexpr std::int32_t lo = std::numeric_limits<std::int16_t>::min();
      constexpr std::int32_t hi = std::numeric_limits<std::int16_t>::max();
      const int i0 = bx * b, run = std::min(b, d.x - i0);
      std::int16_t* const brickRecords = records_.data() + std::size_t(bi) * b3 * 4;
      for (int lz = 0; lz < b; ++lz) {
        const int k = bz * b + lz;
        const int km = std::max(k - 1, 0), kp = std::min(k + 1, d.z - 1);
        for (int ly = 0; ly < b; ++ly) {
          const int j = by * b + ly;
          std::int16_t* r = brickRecords + 4 * std::size_t(b) * (std::size_t(ly) + std::size_t(b) * std::size_t(lz));
          if (j >= d.y || k >= d.z) {  // padding row of a border brick: never read
            std::fill(r, r + 4 * b, std::int16_t(0));
            continue;
          }
          const int jm = std::max(j - 1, 0), jp = std::min(j + 1, d.y - 1);
          // The row (j, k) and its four neighbour rows in the linear volume; one brick row of
          // records (consecutive in the bricked layout).
          const T* row = src + v.index(0, j, k);
          const T* rowYm = src + v.index(0, jm, k);
          const T* rowYp = src + v.index(0, jp, k);
          const T* rowZm = src + v.index(0, j, km);
          const T* rowZp = src + v.index(0, j, kp);
          for (int lx = 0; lx < run; ++lx, r += 4) {
            const int i = i0 + lx;
            const int im = std::max(i - 1, 0), ip = std::min(i + 1, d.x - 1);
            const std::int32_t val = std::int32_t(row[i]);
            const std::int32_t dx = std::int32_t(row[ip]) - std::int32_t(row[im]);
            const std::int32_t dy = std::int32_t(rowYp[i]) - std::int32_t(rowYm[i]);
            const std::int32_t dz = std::int32_t(rowZp[i]) - std::int32_t(rowZm[i]);
            ok &= dx >= lo && dx <= hi && dy >= lo && dy <= hi && dz >= lo && dz <= hi;
            r[0] = std::int16_t(std::uint16_t(val));  // UInt16: the same 16 bits, read back unsigned
            r[1] = std::int16_t(dx);
            r[2] = std::int16_t(dy);
            r[3] = std::int16_t(dz);
          }
          std::fill(r, r + 4 * (b - run), std::int16_t(0));  // padding voxels of the row
        }
      }
      if (!ok) fits.store(false, std::memory_order_relaxed);
    });
  });
  if (fits) gLiveBytes.fetch_add(byteSize(), std::memory_order_relaxed);
  if (!fits) {
    records_.reset();
    reason_ = "a central difference exceeds 16 bits";
  }
}

const GradientRecords& GradientRecords::of(const DataSource& source, int brickSize) {
  return source.derived<GradientRecords>(key(brickSize), [&] {
    return GradientRecords(source.volume(), BrickedVolume::of(source, brickSize));
  });
}

}  // namespace vobj::render
