#include "vobj/render/gradient_records.h"

#include <algorithm>
#include <atomic>
#include <limits>
#include <string>

#include "vobj/core/parallel.h"

namespace vobj::render {

GradientRecords::GradientRecords(std::shared_ptr<const Volume> v, const BrickedVolume& bricked) : keep_(std::move(v)) {
  const Volume& vol = *keep_;
  dims_ = vol.dims();
  bricks_ = bricked.bricks();
  brickSize_ = bricked.brickSize();
  unsignedValue_ = vol.type() == VoxelType::UInt16;
  if (!supports(vol.type())) {
    reason_ = "float voxels";
    return;
  }
  source_ = &vol;
  const std::size_t b3 = std::size_t(brickSize_) * std::size_t(brickSize_) * std::size_t(brickSize_);
  slots_ = std::make_unique<BrickSlots>(bricked.brickCount(), b3 * 8, 16, true);
}

GradientRecords::GradientRecords(const Volume& v, const BrickedVolume& bricked)
    : GradientRecords(std::shared_ptr<const Volume>(&v, [](const Volume*) {}), bricked) {
  if (!slots_) return;
  std::atomic<bool> fits{true};
  parallelFor(0, bricked.brickCount(), [&](std::int64_t b) {
    if (fits.load(std::memory_order_relaxed) && !ensure(b, 0)) fits.store(false, std::memory_order_relaxed);
  });
  keep_.reset();
  source_ = nullptr;
  if (!fits) {
    slots_.reset();
    reason_ = "a central difference exceeds 16 bits";
    return;
  }
  slots_->pin();
}

bool GradientRecords::ensure(std::int64_t b, std::uint32_t frame, std::size_t budget, bool* filledNow) const {
  if (!slots_) return false;
  if (!source_) return true;  // eager: every brick was filled and fits
  return slots_->ensure(
      b, frame, [&](std::byte* dst) { return fill(b, reinterpret_cast<std::int16_t*>(dst)); }, budget, filledNow);
}

// The brick's records, one brick row of records (consecutive in the bricked layout) from the row
// (j, k) of the linear volume and its four neighbour rows; padding records of border bricks zero.
bool GradientRecords::fill(std::int64_t bi, std::int16_t* brickRecords) const {
  const Volume& v = *source_;
  const glm::ivec3 d = dims_;
  const int b = brickSize_;
  bool ok = true;
  visitVoxelType(v.type(), [&](auto tag) {
    using T = decltype(tag);
    if constexpr (std::is_floating_point_v<T>) {
      ok = false;
    } else {
      const T* src = reinterpret_cast<const T*>(v.rawBytes().data());
      const glm::ivec3 nb = bricks_;
      const int bx = int(bi % nb.x), by = int((bi / nb.x) % nb.y), bz = int(bi / (std::int64_t(nb.x) * nb.y));
      constexpr std::int32_t lo = std::numeric_limits<std::int16_t>::min();
      constexpr std::int32_t hi = std::numeric_limits<std::int16_t>::max();
      const int i0 = bx * b, run = std::min(b, d.x - i0);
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
    }
  });
  return ok;
}

const GradientRecords& GradientRecords::of(const DataSource& source, int brickSize) {
  return source.derived<GradientRecords>(key(brickSize), [&] {
    return GradientRecords(source.volumePtr(), BrickedVolume::of(source, brickSize));
  });
}

}  // namespace vobj::render
