#include "vobj/core/volume.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>

#include "vobj/core/error.h"

namespace vobj {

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

void Volume::setWorldFromVoxel(const dmat4& m) {
  voxelFromWorld_ = invertAffine(m, "worldFromVoxel");
  worldFromVoxel_ = m;
}

void Volume::checkType(VoxelType t) const {
  if (t != type_)
    throw ArgumentError(std::string("volume holds ") + toString(type_) + " voxels, accessed as " + toString(t));
}

double Volume::storedValue(std::size_t i) const {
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

void Volume::setStoredValue(std::size_t i, double v) {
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
