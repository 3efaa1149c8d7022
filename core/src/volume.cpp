#include "vobj/core/volume.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>

#include <sys/mman.h>
#include <unistd.h>

#include "vobj/core/error.h"
#include "vobj/core/voxel_ranges.h"

namespace vobj {

namespace {
// Returns the whole pages inside [begin, end) of the allocation at base to the system: they read
// as zeros until written again (Linux MADV_DONTNEED on private anonymous memory).
void releaseMemory(std::byte* base, std::size_t size, std::size_t begin, std::size_t end) {
  end = std::min(end, size);
  if (begin >= end) return;
  const std::uintptr_t page = std::uintptr_t(sysconf(_SC_PAGESIZE));
  const std::uintptr_t a = (std::uintptr_t(base) + begin + page - 1) / page * page;
  const std::uintptr_t b = (std::uintptr_t(base) + end) / page * page;
  if (a < b) madvise(reinterpret_cast<void*>(a), b - a, MADV_DONTNEED);
}
}  // namespace

std::size_t voxelSize(VoxelType t) {
  switch (t) {
    case VoxelType::UInt8: return 1;
    case VoxelType::Int16:
    case VoxelType::UInt16: return 2;
    case VoxelType::Float32: return 4;
  }
  return 0;
}

const char* toString(VoxelType t) {
  switch (t) {
    case VoxelType::UInt8: return "uint8";
    case VoxelType::Int16: return "int16";
    case VoxelType::UInt16: return "uint16";
    case VoxelType::Float32: return "float32";
  }
  return "?";
}

Volume::Volume(glm::ivec3 dims, VoxelType type, const dmat4& worldFromVoxel, VoxelInit init)
    : dims_(dims), type_(type) {
  if (dims.x <= 0 || dims.y <= 0 || dims.z <= 0)
    throw GeometryError("volume dimensions must be positive, got " + std::to_string(dims.x) + "x" +
                        std::to_string(dims.y) + "x" + std::to_string(dims.z));
  if (voxelCount() > maxVoxels) throw GeometryError("volume has too many voxels: " + std::to_string(voxelCount()));
  setWorldFromVoxel(worldFromVoxel);
  bytes_.resize(std::size_t(voxelCount()) * voxelSize(type));
  if (init == VoxelInit::Zero) std::memset(bytes_.data(), 0, bytes_.size());
}

Volume::Volume(const Volume& o)
    : rescaleSlope(o.rescaleSlope), rescaleIntercept(o.rescaleIntercept), metadata(o.metadata), dims_(o.dims_),
      type_(o.type_), worldFromVoxel_(o.worldFromVoxel_), voxelFromWorld_(o.voxelFromWorld_),
      bytes_((o.resident(), o.bytes_)), ranges_(o.ranges_) {}

Volume::Volume(Volume&& o) noexcept
    : rescaleSlope(o.rescaleSlope), rescaleIntercept(o.rescaleIntercept), metadata(std::move(o.metadata)),
      dims_(o.dims_), type_(o.type_), worldFromVoxel_(o.worldFromVoxel_), voxelFromWorld_(o.voxelFromWorld_),
      bytes_(std::move(o.bytes_)), ranges_(std::move(o.ranges_)), out_(o.out_.load()),
      bringBack_(std::move(o.bringBack_)) {
  o.out_.store(false);
}

Volume& Volume::operator=(const Volume& o) {
  if (this != &o) *this = Volume(o);
  return *this;
}

Volume& Volume::operator=(Volume&& o) noexcept {
  if (this == &o) return *this;
  rescaleSlope = o.rescaleSlope;
  rescaleIntercept = o.rescaleIntercept;
  metadata = std::move(o.metadata);
  dims_ = o.dims_;
  type_ = o.type_;
  worldFromVoxel_ = o.worldFromVoxel_;
  voxelFromWorld_ = o.voxelFromWorld_;
  bytes_ = std::move(o.bytes_);
  ranges_ = std::move(o.ranges_);
  out_.store(o.out_.load());
  bringBack_ = std::move(o.bringBack_);
  o.out_.store(false);
  return *this;
}

void Volume::moveVoxelsOut(const std::function<void(const std::byte*, const ReleaseBytes&)>& copyOut,
                           std::function<void(std::span<std::byte>)> bringBack) const {
  std::lock_guard<std::mutex> lock(outMutex_);
  if (out_.load(std::memory_order_acquire)) return;
  bringBack_ = std::move(bringBack);
  out_.store(true, std::memory_order_release);  // readers from now on wait for the lock
  std::byte* base = bytes_.data();
  const std::size_t size = bytes_.size();
  const ReleaseBytes release = [base, size](std::size_t begin, std::size_t end) {
    releaseMemory(base, size, begin, end);
  };
  copyOut(base, release);
}

void Volume::bringBack() const {
  std::lock_guard<std::mutex> lock(outMutex_);
  if (!out_.load(std::memory_order_acquire)) return;  // another reader brought them back
  bringBack_(std::span<std::byte>(bytes_.data(), bytes_.size()));
  bringBack_ = nullptr;
  out_.store(false, std::memory_order_release);
}

void Volume::setWorldFromVoxel(const dmat4& m) {
  voxelFromWorld_ = invertAffine(m, "worldFromVoxel");
  worldFromVoxel_ = m;
}

void Volume::checkType(VoxelType t) const {
  if (t != type_)
    throw ArgumentError(std::string("volume holds ") + toString(type_) + " voxels, accessed as " + toString(t));
}

double Volume::storedValue(std::size_t i) const {
  resident();
  const std::byte* p = bytes_.data() + i * voxelSize(type_);
  switch (type_) {
    case VoxelType::UInt8: return double(*reinterpret_cast<const std::uint8_t*>(p));
    case VoxelType::Int16: { std::int16_t v; std::memcpy(&v, p, 2); return v; }
    case VoxelType::UInt16: { std::uint16_t v; std::memcpy(&v, p, 2); return v; }
    case VoxelType::Float32: { float v; std::memcpy(&v, p, 4); return v; }
  }
  return 0.0;
}

namespace {
template <class T>
T clampRound(double v) {
  if (std::isnan(v)) return T(0);
  const double lo = double(std::numeric_limits<T>::lowest()), hi = double(std::numeric_limits<T>::max());
  return T(std::clamp(std::nearbyint(v), lo, hi));
}
}  // namespace

void Volume::setRanges(std::shared_ptr<const VoxelRanges> r) {
  if (r && (!r->complete() || r->dims() != dims_ || r->type() != type_))
    throw ArgumentError("voxel ranges of another grid, another voxel type or not every slice");
  ranges_ = std::move(r);
}

void Volume::setStoredValue(std::size_t i, double v) {
  resident();
  dropRanges();
  std::byte* p = bytes_.data() + i * voxelSize(type_);
  switch (type_) {
    case VoxelType::UInt8: { auto x = clampRound<std::uint8_t>(v); std::memcpy(p, &x, 1); break; }
    case VoxelType::Int16: { auto x = clampRound<std::int16_t>(v); std::memcpy(p, &x, 2); break; }
    case VoxelType::UInt16: { auto x = clampRound<std::uint16_t>(v); std::memcpy(p, &x, 2); break; }
    case VoxelType::Float32: { float x = float(v); std::memcpy(p, &x, 4); break; }
  }
}

std::pair<double, double> Volume::valueRange() const {
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  const std::size_t n = std::size_t(voxelCount());
  for (std::size_t i = 0; i < n; ++i) {
    const double v = storedValue(i);
    if (std::isnan(v)) continue;
    lo = std::min(lo, v);
    hi = std::max(hi, v);
  }
  if (lo > hi) return {std::nan(""), std::nan("")};
  double a = lo * rescaleSlope + rescaleIntercept, b = hi * rescaleSlope + rescaleIntercept;
  if (a > b) std::swap(a, b);
  return {a, b};
}

}  // namespace vobj
