#pragma once
// A voxel grid in patient space: the unit every loader produces and every renderer consumes.
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <mutex>
#include <optional>
#include <span>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include <glm/glm.hpp>

#include "vobj/core/affine.h"

namespace vobj {

class VoxelRanges;  // vobj/core/voxel_ranges.h

enum class VoxelType : std::uint8_t { UInt8, Int16, UInt16, Float32 };
// Whether a new Volume's voxels are zeroed. Loaders that write every voxel ask for Uninitialized:
// zero-filling a 70 MB CT costs a serial pass (and all first-touch page faults) before decoding.
enum class VoxelInit : std::uint8_t { Zero, Uninitialized };
std::size_t voxelSize(VoxelType t);
const char* toString(VoxelType t);

template <class T>
constexpr VoxelType voxelTypeOf();
template <> constexpr VoxelType voxelTypeOf<std::uint8_t>() { return VoxelType::UInt8; }
template <> constexpr VoxelType voxelTypeOf<std::int16_t>() { return VoxelType::Int16; }
template <> constexpr VoxelType voxelTypeOf<std::uint16_t>() { return VoxelType::UInt16; }
template <> constexpr VoxelType voxelTypeOf<float>() { return VoxelType::Float32; }

// Calls f(T{}) with T the C++ type of t (std::uint8_t, std::int16_t, std::uint16_t, float), so code
// templated on the voxel type is dispatched in one place. Every branch must return the same type.
template <class F>
decltype(auto) visitVoxelType(VoxelType t, F&& f) {
  switch (t) {
    case VoxelType::UInt8: return f(std::uint8_t{});
    case VoxelType::Int16: return f(std::int16_t{});
    case VoxelType::UInt16: return f(std::uint16_t{});
    case VoxelType::Float32: break;
  }
  return f(float{});
}

// What one value of a label volume stands for (a DICOM SEG's segment).
struct LabelName {
  int value = 0;
  std::string name;         // Segment Label
  std::string description;  // Segment Description, "" when none
};

// What a loader knows about where a volume came from and what its values mean.
struct VolumeMetadata {
  std::string modality;             // DICOM Modality: CT, PT, MR, ... ("" when unknown)
  std::string frameOfReferenceUid;  // volumes sharing it are already aligned
  std::string studyInstanceUid;
  std::string seriesInstanceUid;
  std::string seriesDescription;
  std::string sourcePath;  // file or folder it was read from
  std::string valueUnit;   // unit of value(): "HU", "BQML", "PROPCNTS", "" ...
  int timeIndex = 0;       // position in a time series, 0 for a static volume
  int timeCount = 1;       // number of time points in its series
  std::optional<double> timeValueMs;  // trigger time or acquisition time offset, when known
  // The fourth dimension of a series of several volumes: the DICOM key that told them apart
  // ("InstanceNumber", "EchoNumbers", ...) and what it means ("time", "phase", "echo", "b-value",
  // "frame type", "index"); both "" for a static volume.
  std::string timeKey, timeMeaning;
  std::optional<double> echoTimeMs, repetitionTimeMs, bValue;
  std::optional<dvec3> diffusionGradient;
  std::string frameType;     // ImageType / FrameType, values joined by '\'
  std::string manufacturer;  // for the BIDS sidecar
  int seriesNumber = 0;
  std::optional<double> suvFactor;    // value() * suvFactor = body-weight SUV (g/ml)
  std::string suvReason;              // why there is no SUV factor, when there is none
  bool monochrome1 = false;           // display inverted (values are not changed)
  std::vector<LabelName> labelNames;  // a label volume's values, when its file names them (DICOM SEG)
  std::vector<std::string> warnings;  // geometry and value caveats found while loading
};

// Voxels stored as `type` with physical value = stored * rescaleSlope + rescaleIntercept.
// Index (i, j, k) -> i + nx * (j + ny * k), 64-bit. Voxel centres sit at integer indices;
// worldFromVoxel maps index space to patient LPS millimetres and may be any invertible affine
// (oblique, anisotropic, sheared for gantry tilt).
class Volume {
 public:
  // Allocates zeroed voxels (or leaves them unset for VoxelInit::Uninitialized: the caller then
  // writes every voxel). Throws GeometryError for non-positive dimensions, more than maxVoxels
  // voxels, or a non-invertible worldFromVoxel.
  Volume(glm::ivec3 dims, VoxelType type, const dmat4& worldFromVoxel, VoxelInit init = VoxelInit::Zero);
  // A copy holds its own voxels (brought back first when they were moved out).
  Volume(const Volume& o);
  Volume(Volume&& o) noexcept;
  Volume& operator=(const Volume& o);
  Volume& operator=(Volume&& o) noexcept;
  ~Volume() = default;

  static constexpr std::int64_t maxVoxels = std::int64_t(1) << 34;

  glm::ivec3 dims() const { return dims_; }
  VoxelType type() const { return type_; }
  std::int64_t voxelCount() const { return std::int64_t(dims_.x) * dims_.y * dims_.z; }
  std::size_t byteSize() const { return bytes_.size(); }

  std::size_t index(int i, int j, int k) const {
    return std::size_t(i) + std::size_t(dims_.x) * (std::size_t(j) + std::size_t(dims_.y) * std::size_t(k));
  }
  bool contains(int i, int j, int k) const {
    return i >= 0 && j >= 0 && k >= 0 && i < dims_.x && j < dims_.y && k < dims_.z;
  }

  // Typed access; throws ArgumentError when T does not match type().
  template <class T>
  std::span<T> voxels() {
    checkType(voxelTypeOf<T>());
    resident();
    dropRanges();
    return {reinterpret_cast<T*>(bytes_.data()), std::size_t(voxelCount())};
  }
  template <class T>
  std::span<const T> voxels() const {
    checkType(voxelTypeOf<T>());
    resident();
    return {reinterpret_cast<const T*>(bytes_.data()), std::size_t(voxelCount())};
  }
  std::span<std::byte> rawBytes() {
    resident();
    dropRanges();
    return bytes_;
  }
  std::span<const std::byte> rawBytes() const {
    resident();
    return bytes_;
  }

  double storedValue(std::size_t index) const;
  void setStoredValue(std::size_t index, double v);  // clamps and rounds to the stored type
  // Physical value (stored * slope + intercept).
  double value(int i, int j, int k) const { return storedValue(index(i, j, k)) * rescaleSlope + rescaleIntercept; }

  double rescaleSlope = 1.0;
  double rescaleIntercept = 0.0;

  const dmat4& worldFromVoxel() const { return worldFromVoxel_; }
  const dmat4& voxelFromWorld() const { return voxelFromWorld_; }
  void setWorldFromVoxel(const dmat4& m);  // throws GeometryError when not invertible
  dvec3 worldPosition(const dvec3& ijk) const { return transformPoint(worldFromVoxel_, ijk); }
  dvec3 spacing() const { return columnLengths(worldFromVoxel_); }

  // Min and max physical value; NaN voxels are ignored (both NaN when every voxel is NaN).
  std::pair<double, double> valueRange() const;

  // Block value ranges taken while the voxels were written (voxel_ranges.h), or null. Non-const
  // access to the voxels (voxels(), rawBytes(), setStoredValue()) drops them, so they always
  // describe the voxels as they are. setRanges() throws ArgumentError unless `r` is complete and
  // of this grid and voxel type.
  const VoxelRanges* ranges() const { return ranges_.get(); }
  const std::shared_ptr<const VoxelRanges>& rangesPtr() const { return ranges_; }
  void setRanges(std::shared_ptr<const VoxelRanges> r);

  // One copy of the voxels. A renderer that holds every voxel of this volume in a layout of its
  // own (render/accel/bricked_volume.h) may take them out of this volume's memory, so that the process
  // keeps one copy: moveVoxelsOut(copyOut, bringBack) calls copyOut(voxels, release), which copies
  // the voxels out and calls release(byteBegin, byteEnd) for the byte ranges it has copied (their
  // memory is returned to the system at once, so the two copies never coexist whole). Any later
  // access to the voxels (every accessor above, copies) first calls bringBack(bytes), which writes
  // them back, under a lock; readers that come while copyOut runs wait for it. So the accessors
  // always return this volume's voxels, but pointers taken from them BEFORE the move read zeros
  // where memory was released: only a caller that knows no reader holds one may move the voxels
  // out (DataSource::singleCopy()). copyOut must not use this volume's accessors. Nothing happens
  // when the voxels are out already; an exception from copyOut propagates, with bringBack set.
  using ReleaseBytes = std::function<void(std::size_t begin, std::size_t end)>;
  void moveVoxelsOut(const std::function<void(const std::byte* voxels, const ReleaseBytes& release)>& copyOut,
                     std::function<void(std::span<std::byte> bytes)> bringBack) const;
  // Whether the voxels are out of this volume's memory now (moveVoxelsOut, not brought back).
  bool voxelsMovedOut() const { return out_.load(std::memory_order_acquire); }

  VolumeMetadata metadata;

 private:
  void checkType(VoxelType t) const;
  // Only when set, so that threads writing different voxels of a volume without ranges (the
  // loaders) never write this member concurrently.
  void dropRanges() {
    if (ranges_) ranges_.reset();
  }
  void resident() const {
    if (out_.load(std::memory_order_acquire)) bringBack();
  }
  void bringBack() const;
  // Default-initialising allocator: resize() leaves bytes unset unless the constructor zeroes them.
  template <class T>
  struct DefaultInitAllocator : std::allocator<T> {
    template <class U>
    struct rebind {
      using other = DefaultInitAllocator<U>;
    };
    template <class U>
    void construct(U* p) noexcept {
      ::new (static_cast<void*>(p)) U;
    }
    template <class U, class... Args>
    void construct(U* p, Args&&... args) {
      ::new (static_cast<void*>(p)) U(std::forward<Args>(args)...);
    }
  };
  glm::ivec3 dims_;
  VoxelType type_;
  dmat4 worldFromVoxel_;
  dmat4 voxelFromWorld_;
  // Mutable: bringBack() rewrites the same voxels into them (see moveVoxelsOut()).
  mutable std::vector<std::byte, DefaultInitAllocator<std::byte>> bytes_;
  std::shared_ptr<const VoxelRanges> ranges_;
  mutable std::atomic<bool> out_{false};
  mutable std::mutex outMutex_;
  mutable std::function<void(std::span<std::byte>)> bringBack_;
};

}  // namespace vobj
