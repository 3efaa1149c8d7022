#pragma once
// Packet kernels of the segmented renderer (internal header): the brick-wise mono renderer
// (monoPacketBrick) and the multi-object renderer (multiPacket).
//
// The segments queued at one brick are marched N at a time, one segment per SIMD lane, where N
// is one or two Highway vectors of floats (with two, each operation is issued for two
// independent halves, so their dependency chains overlap): 32 lanes on AVX-512, 16 on AVX2, 8 on
// 128-bit targets. Every lane computes its sample position, cell, leaf visibility, the 8 + 32
// voxel gather of the trilinear value and gradient, the transfer table lookup, Blinn-Phong
// shading and Eq. 1 compositing with the very operations of shading.h's scalar sampleObject() /
// classifyShade() / shadeInline() / compositeOver(), in the same order and without fused
// multiply-adds, so each lane produces the scalar code's bits. A lane whose segment leaves the
// brick, ends or terminates is refilled with the next queued segment, so lanes stay busy while
// the brick is in cache.
//
// The kernels are written once (packet_kernel-inl.h) and compiled for every Highway target
// (packet_kernel.cpp); the target is chosen once per process from the CPU and VOBJ_SIMD. Objects
// the kernels do not take (packetObject()) and CPUs without a SIMD target run the scalar path.
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include <glm/glm.hpp>

#include "vobj/render/accel/visibility.h"
#include "vobj/render/kernels/shading.h"
#include "vobj/render/renderers/render_stats.h"

// Declared only: the kernels read the raw pointers packetObject() and useRecords() copy, so
// changes to these classes do not recompile the per-target kernel files.
namespace vobj::render {
class BrickedVolume;
class GradientRecords;
}  // namespace vobj::render

namespace vobj::render::detail {

struct MonoSeg {
  std::uint32_t pixel;
  std::int64_t k, kEnd;
};

// What the kernel reads of one object (built by packetObject()).
struct PacketObject {
  // One or two vectors of the chosen target (packetLanes()).
  int lanes = 8;
  VoxelType type = VoxelType::Int16;
  const void* voxels = nullptr;
  // BrickedVolume::address() as arithmetic: off_a(i) = (i >> brickShift) * brickStride[a] +
  // ((i & (B - 1)) << (a * brickShift)), a = x, y, z (the offX32() tables, without the loads).
  glm::ivec3 brickStride{0};
  glm::ivec3 dims{0};
  const std::uint8_t* leafBits = nullptr;  // padded (ObjectVisibility)
  int leafShift = 0;
  glm::ivec3 leafNodes{0};
  bool skip = true;
  int brickShift = 0;
  float slope = 1.0f, icpt = 0.0f;
  // GradientRecords::data() (null: every cell gathers its 32 voxels); v unsigned for UInt16.
  const std::int16_t* records = nullptr;
  bool recordsUnsigned = false;
  // PreparedObject::regions: the baked table and the material of each.
  struct Region {
    const glm::vec4* table = nullptr;
    int tableSize = 0;
    float tableLo = 0.0f, tableScale = 0.0f;
    Material material;
    // Pre-integration: the region's tables, looked up lane by lane with classifyPreIntegrated().
    const TransferTable* transfer = nullptr;
    const PreIntegrationTable* preIntegrated = nullptr;
  };
  std::vector<Region> regions;
  // PreparedObject::preIntegrated: lanes take their front and back values half a step either
  // side of the sample (sampleObjectPreIntegrated()); gradient records are not read.
  bool preIntegrated = false;
  // Label volume (PreparedObject::labelAccess) and PreparedObject::regionOfLabel, when labelled.
  bool labelled = false;
  LabelAccessor labels;
  const std::uint16_t* regionOfLabel = nullptr;
  int regionOfLabelSize = 0;
  bool shading = true;
  glm::mat3 gradientToWorld{1.0f};
  const FrameLights* lights = nullptr;
};

// The rays of a tile as the segmented renderer keeps them.
struct PacketRays {
  const ObjectRay* objRays = nullptr;  // objRays[pixel * stride + object]
  std::size_t stride = 1, object = 0;
  glm::vec4* acc = nullptr;
  const glm::vec3* toViewer = nullptr;
  std::uint8_t* done = nullptr;
  MonoSeg* segs = nullptr;
  double stepMm = 1.0;
  float earlyTermination = 1.0f;
};

struct PacketCounters {
  std::uint64_t samples = 0, shaded = 0, leafSkipped = 0, earlyTerminations = 0;
  std::uint64_t steps = 0;  // iterations of all lanes
  std::uint64_t shadeCalls = 0;  // mono: steps with a working lane (one shade() call each)
  std::uint64_t recordSamples = 0;  // samples reconstructed from GradientRecords
};

// Callbacks into the renderer: a segment left the brick (queue it at its next visible brick);
// a sample was taken (tests' sample recorder; may be null).
struct PacketHooks {
  void* ctx = nullptr;
  void (*leave)(void* ctx, std::uint32_t seg) = nullptr;
  void (*record)(void* ctx, std::uint32_t pixel, std::int64_t k) = nullptr;
  void (*recordObject)(void* ctx, std::uint32_t pixel, std::size_t object, std::int64_t k) = nullptr;
};

// The packet kernels' Highway target, chosen on first use: the best one this CPU supports among
// those compiled, except the emulated ones. Environment VOBJ_SIMD=0 (or scalar): none, the
// scalar kernel runs; VOBJ_SIMD=avx512 (avx3), avx2, sse4, ...: that target or a lower one;
// VOBJ_SIMD=emu128: Highway's portable C++ target. Another value throws ArgumentError.
// Lanes of the widest kernel (two vectors): 32 (AVX-512), 16 (AVX2), 8 (128-bit), 0 (none).
int packetLanesAvailable();
// True when packetLanesAvailable() > 0.
bool packetKernelAvailable();
// The lanes to run for a request: one vector's lanes when `requested` is exactly that, else the
// widest.
int packetLanes(int requested);
// The chosen target's name ("avx3", "avx2", "sse4", "emu128", ...; "scalar": none), and every
// compiled target, those this CPU lacks marked.
std::string packetTargetName();
std::string packetTargets();

// Fills `out` for object `o` over `bricked` storage when the kernel handles it: integer
// shininess in [0, 1024] in every region, at most 8 lights, 32-bit offsets (voxels and labels;
// voxel storage under 2 GiB, for byte-offset gathers), sample indices that fit in 31 bits.
// False: use the scalar path. `lanes` comes from packetLanes(); gradient records are added by
// useRecords().
bool packetObject(const PreparedObject& o, const BrickedVolume& bricked, const ObjectVisibility& vis,
                  bool skipEmpty, const FrameLights& lights, int lanes, PacketObject& out);

// Multi-object segments sharing one list of active objects (scene order): lanes are segments;
// at every sample each active object is sampled and composited in order, then the ray's
// termination is tested, as the scalar multi renderer does. objects[j] is the PacketObject of
// rays' object index objectIndex[j]; at most 8 objects. counters[j] receives object j's counts
// (earlyTerminations on counters[0]); hooks.recordObject, when set, gets every sample taken.
struct MultiSeg {
  std::uint32_t pixel;
  std::int64_t kBegin, kEnd;
};
void multiPacket(const PacketObject* const* objects, const std::size_t* objectIndex, int objectCount,
                 const PacketRays& rays, const MultiSeg* segs, std::size_t count, PacketCounters* counters,
                 const PacketHooks& hooks);

// Lets the kernels read `records` (when available) for out's object.
void useRecords(PacketObject& out, const GradientRecords& records);

// Advances the segments queue[0 .. count) (indices into rays.segs) through brick `brick`.
void monoPacketBrick(const PacketObject& o, const PacketRays& rays, const glm::ivec3& brick,
                     const std::uint32_t* queue, std::size_t count, PacketCounters& counters,
                     const PacketHooks& hooks);

}  // namespace vobj::render::detail
