#include "vobj/core/voxel_ranges.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <type_traits>

#include "vobj/core/error.h"
#include "vobj/core/parallel.h"

namespace vobj {

namespace {

// Element-wise running min / max of a row into lo / hi (a loop the compiler vectorizes).
template <class T>
void accumulateRow(const T* __restrict row, T* __restrict lo, T* __restrict hi, std::size_t n) {
  for (std::size_t i = 0; i < n; ++i) {
    lo[i] = std::min(lo[i], row[i]);
    hi[i] = std::max(hi[i], row[i]);
  }
}

// The ranges of one slice's blocks over [y0, y0 + L] x [x0, x0 + L] (clamped) into lo / hi
// (blocks.x * blocks.y each). Integers separably: the rows a row of blocks covers are folded
// element-wise into one row of minima and maxima, then each block takes its window of that row
// (contiguous, vectorized loops, about 1.25 reads per voxel).
template <class T>
void sliceRanges(const T* d, glm::ivec3 n, glm::ivec3 blocks, int L, float* lo, float* hi) {
  const std::size_t nx = std::size_t(n.x);
  if constexpr (std::is_integral_v<T>) {
    thread_local std::vector<T> rl, rh;
    rl.resize(nx + std::size_t(L) + 1);
    rh.resize(rl.size());
    for (int by = 0; by < blocks.y; ++by) {
      const int y0 = by * L, y1 = std::min(y0 + L, n.y - 1);
      const T* first = d + nx * std::size_t(y0);
      std::copy(first, first + nx, rl.begin());
      std::copy(first, first + nx, rh.begin());
      for (int j = y0 + 1; j <= y1; ++j) accumulateRow(d + nx * std::size_t(j), rl.data(), rh.data(), nx);
      // Clamped: a window past the grid's end ends at its last voxel.
      std::fill(rl.begin() + std::ptrdiff_t(nx), rl.end(), rl[nx - 1]);
      std::fill(rh.begin() + std::ptrdiff_t(nx), rh.end(), rh[nx - 1]);
      for (int bx = 0; bx < blocks.x; ++bx) {
        const std::size_t x0 = std::size_t(bx) * std::size_t(L);
        T l = rl[x0], h = rh[x0];
        for (std::size_t i = x0 + 1; i <= x0 + std::size_t(L); ++i) {
          l = std::min(l, rl[i]);
          h = std::max(h, rh[i]);
        }
        lo[std::size_t(bx) + std::size_t(blocks.x) * std::size_t(by)] = float(l);
        hi[std::size_t(bx) + std::size_t(blocks.x) * std::size_t(by)] = float(h);
      }
    }
  } else {
    for (int by = 0; by < blocks.y; ++by) {
      const int y0 = by * L, y1 = std::min(y0 + L, n.y - 1);
      for (int bx = 0; bx < blocks.x; ++bx) {
        const int x0 = bx * L, x1 = std::min(x0 + L, n.x - 1);
        float l = std::numeric_limits<float>::infinity(), h = -l;
        bool finite = true;
        for (int j = y0; j <= y1; ++j) {
          const T* line = d + nx * std::size_t(j);
          for (int i = x0; i <= x1; ++i) {
            const float x = float(line[i]);
            finite = finite && std::isfinite(x);
            l = std::min(l, x);
            h = std::max(h, x);
          }
        }
        if (!finite) l = h = std::numeric_limits<float>::quiet_NaN();
        lo[std::size_t(bx) + std::size_t(blocks.x) * std::size_t(by)] = l;
        hi[std::size_t(bx) + std::size_t(blocks.x) * std::size_t(by)] = h;
      }
    }
  }
}

float nanMin(float a, float b) { return std::isnan(a) || std::isnan(b) ? std::numeric_limits<float>::quiet_NaN() : std::min(a, b); }
float nanMax(float a, float b) { return std::isnan(a) || std::isnan(b) ? std::numeric_limits<float>::quiet_NaN() : std::max(a, b); }

}  // namespace

VoxelRanges::VoxelRanges(glm::ivec3 dims, VoxelType type, int blockSize)
    : dims_(dims), type_(type), blockSize_(blockSize) {
  if (dims.x <= 0 || dims.y <= 0 || dims.z <= 0 || blockSize <= 0)
    throw ArgumentError("voxel ranges need positive dimensions and block size (block " + std::to_string(blockSize) + ")");
  blocks_ = (dims + glm::ivec3(blockSize - 1)) / blockSize;
  const std::size_t count = std::size_t(blocks_.x) * std::size_t(blocks_.y) * std::size_t(blocks_.z);
  lo_.assign(count, std::numeric_limits<float>::infinity());
  hi_.assign(count, -std::numeric_limits<float>::infinity());
  rowLocks_ = std::make_unique<std::mutex[]>(std::size_t(blocks_.z));
  added_.assign(std::size_t(dims.z), 0);
}

VoxelRanges::VoxelRanges(VoxelRanges&& o) noexcept
    : dims_(o.dims_), blocks_(o.blocks_), type_(o.type_), blockSize_(o.blockSize_), lo_(std::move(o.lo_)),
      hi_(std::move(o.hi_)), rowLocks_(std::move(o.rowLocks_)), added_(std::move(o.added_)), slicesAdded_(o.slicesAdded_) {}

VoxelRanges::~VoxelRanges() = default;

void VoxelRanges::addSlice(int k, const void* slice) {
  if (k < 0 || k >= dims_.z) throw ArgumentError("voxel ranges: slice " + std::to_string(k) + " outside the grid");
  const std::size_t perSlice = std::size_t(blocks_.x) * std::size_t(blocks_.y);
  thread_local std::vector<float> sl, sh;
  sl.resize(perSlice);
  sh.resize(perSlice);
  visitVoxelType(type_, [&](auto tag) {
    using T = decltype(tag);
    sliceRanges<T>(static_cast<const T*>(slice), dims_, blocks_, blockSize_, sl.data(), sh.data());
  });
  // Slice k lies in block row k / L and, on a block boundary, in the row below's one-voxel overlap.
  const int row = k / blockSize_;
  for (int bz = row; bz >= std::max(row - 1, 0); --bz) {
    if (bz < row && k != bz * blockSize_ + blockSize_) break;
    std::lock_guard<std::mutex> lock(rowLocks_[std::size_t(bz)]);
    float* lo = lo_.data() + perSlice * std::size_t(bz);
    float* hi = hi_.data() + perSlice * std::size_t(bz);
    for (std::size_t i = 0; i < perSlice; ++i) {
      lo[i] = nanMin(lo[i], sl[i]);
      hi[i] = nanMax(hi[i], sh[i]);
    }
  }
  std::lock_guard<std::mutex> lock(countLock_);
  if (!added_[std::size_t(k)]) ++slicesAdded_;
  added_[std::size_t(k)] = 1;
}

VoxelRanges VoxelRanges::of(const Volume& v, int blockSize) {
  VoxelRanges r(v.dims(), v.type(), blockSize);
  const std::byte* d = v.rawBytes().data();
  const std::size_t sliceBytes = std::size_t(v.dims().x) * std::size_t(v.dims().y) * voxelSize(v.type());
  parallelFor(0, v.dims().z, [&](std::int64_t k) { r.addSlice(int(k), d + sliceBytes * std::size_t(k)); });
  return r;
}

}  // namespace vobj
