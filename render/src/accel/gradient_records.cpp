#include "vobj/render/accel/gradient_records.h"

#include <algorithm>
#include <atomic>
#include <limits>
#include <string>

#include "vobj/core/parallel.h"

namespace vobj::render {

GradientRecords::GradientRecords(std::shared_ptr<const Volume> v, const BrickedVolume& bricked)
    : keep_(std::move(v)), bricked_(&bricked) {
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
  bricked_ = nullptr;  // a temporary of the caller's, maybe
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

namespace {

// A voxel row (j, k) of the source: in the linear voxels, or in bricks that hold all of them
// (BrickedVolume::holdAllVoxels(), whose source voxels are out of memory).
template <class T>
struct LinearRows {
  const T* src;
  glm::ivec3 d;
  const T* row(int j, int k) const { return src + std::size_t(d.x) * (std::size_t(j) + std::size_t(d.y) * std::size_t(k)); }
  std::int32_t at(const T* row, int i) const { return std::int32_t(row[i]); }
};
template <class T>
struct BrickedRows {
  const T* src;
  const std::size_t *ox, *oy, *oz;
  const T* row(int j, int k) const { return src + oy[j] + oz[k]; }
  std::int32_t at(const T* row, int i) const { return std::int32_t(row[ox[i]]); }
};

}  // namespace

// The brick's records, one brick row of records (consecutive in the bricked layout) from the row
// (j, k) of the voxels and its four neighbour rows; padding records of border bricks zero.
bool GradientRecords::fill(std::int64_t bi, std::int16_t* brickRecords) const {
  bool ok = true;
  visitVoxelType(source_->type(), [&](auto tag) {
    using T = decltype(tag);
    if constexpr (std::is_floating_point_v<T>) {
      ok = false;
    } else if (bricked_ && bricked_->holdsAllVoxels()) {
      ok = fillFrom(BrickedRows<T>{bricked_->data<T>(), bricked_->offX(), bricked_->offY(), bricked_->offZ()}, bi,
                    brickRecords);
    } else {
      ok = fillFrom(LinearRows<T>{reinterpret_cast<const T*>(source_->rawBytes().data()), dims_}, bi, brickRecords);
    }
  });
  return ok;
}

template <class Rows>
bool GradientRecords::fillFrom(const Rows& rows, std::int64_t bi, std::int16_t* brickRecords) const {
  const glm::ivec3 d = dims_;
  const int b = brickSize_;
  bool ok = true;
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
      const auto* row = rows.row(j, k);
      const auto* rowYm = rows.row(jm, k);
      const auto* rowYp = rows.row(jp, k);
      const auto* rowZm = rows.row(j, km);
      const auto* rowZp = rows.row(j, kp);
      for (int lx = 0; lx < run; ++lx, r += 4) {
        const int i = i0 + lx;
        const int im = std::max(i - 1, 0), ip = std::min(i + 1, d.x - 1);
        const std::int32_t val = rows.at(row, i);
        const std::int32_t dx = rows.at(row, ip) - rows.at(row, im);
        const std::int32_t dy = rows.at(rowYp, i) - rows.at(rowYm, i);
        const std::int32_t dz = rows.at(rowZp, i) - rows.at(rowZm, i);
        ok &= dx >= lo && dx <= hi && dy >= lo && dy <= hi && dz >= lo && dz <= hi;
        r[0] = std::int16_t(std::uint16_t(val));  // UInt16: the same 16 bits, read back unsigned
        r[1] = std::int16_t(dx);
        r[2] = std::int16_t(dy);
        r[3] = std::int16_t(dz);
      }
      std::fill(r, r + 4 * (b - run), std::int16_t(0));  // padding voxels of the row
    }
  }
  return ok;
}

const GradientRecords& GradientRecords::of(const DataSource& source, int brickSize) {
  return source.derived<GradientRecords>(key(brickSize), [&] {
    return GradientRecords(source.volumePtr(), BrickedVolume::of(source, brickSize));
  });
}

}  // namespace vobj::render
