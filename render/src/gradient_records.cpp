#include "vobj/render/gradient_records.h"

#include <algorithm>
#include <atomic>
#include <limits>
#include <string>

#include "vobj/core/parallel.h"

namespace vobj::render {

GradientRecords::GradientRecords(const Volume& v, const BrickedVolume& bricked) {
  if (v.type() == VoxelType::Float32) {
    reason_ = "float voxels";
    return;
  }
  unsignedValue_ = v.type() == VoxelType::UInt16;
  const glm::ivec3 d = v.dims();
  const int b = bricked.brickSize();
  const std::size_t b3 = std::size_t(b) * b * b;
  records_.assign(std::size_t(bricked.brickCount()) * b3 * 4 + 8, 0);  // + 16 bytes of padding
  std::atomic<bool> fits{true};
  visitVoxelType(v.type(), [&](auto tag) {
    using T = decltype(tag);
    const T* src = reinterpret_cast<const T*>(v.rawBytes().data());
    const glm::ivec3 nb = bricked.bricks();
    parallelFor(0, bricked.brickCount(), [&](std::int64_t bi) {
      if (!fits.load(std::memory_order_relaxed)) return;
      const int bx = int(bi % nb.x), by = int((bi / nb.x) % nb.y), bz = int(bi / (std::int64_t(nb.x) * nb.y));
      bool ok = true;
      for (int lz = 0; lz < b; ++lz) {
        const int k = bz * b + lz;
        if (k >= d.z) break;
        const int km = std::max(k - 1, 0), kp = std::min(k + 1, d.z - 1);
        for (int ly = 0; ly < b; ++ly) {
          const int j = by * b + ly;
          if (j >= d.y) break;
          const int jm = std::max(j - 1, 0), jp = std::min(j + 1, d.y - 1);
          for (int lx = 0; lx < b; ++lx) {
            const int i = bx * b + lx;
            if (i >= d.x) break;
            const int im = std::max(i - 1, 0), ip = std::min(i + 1, d.x - 1);
            const auto at = [&](int x, int y, int z) { return std::int32_t(src[v.index(x, y, z)]); };
            const std::int32_t val = at(i, j, k);
            const std::int32_t dx = at(ip, j, k) - at(im, j, k);
            const std::int32_t dy = at(i, jp, k) - at(i, jm, k);
            const std::int32_t dz = at(i, j, kp) - at(i, j, km);
            constexpr std::int32_t lo = std::numeric_limits<std::int16_t>::min();
            constexpr std::int32_t hi = std::numeric_limits<std::int16_t>::max();
            ok &= dx >= lo && dx <= hi && dy >= lo && dy <= hi && dz >= lo && dz <= hi;
            std::int16_t* r = records_.data() + 4 * bricked.address(i, j, k);
            r[0] = std::int16_t(std::uint16_t(val));  // UInt16: the same 16 bits, read back unsigned
            r[1] = std::int16_t(dx);
            r[2] = std::int16_t(dy);
            r[3] = std::int16_t(dz);
          }
        }
      }
      if (!ok) fits.store(false, std::memory_order_relaxed);
    });
  });
  if (!fits) {
    records_.clear();
    records_.shrink_to_fit();
    reason_ = "a central difference exceeds 16 bits";
  }
}

const GradientRecords& GradientRecords::of(const DataSource& source, int brickSize) {
  return source.derived<GradientRecords>("gradient-records/" + std::to_string(brickSize), [&] {
    return GradientRecords(source.volume(), BrickedVolume::of(source, brickSize));
  });
}

}  // namespace vobj::render
