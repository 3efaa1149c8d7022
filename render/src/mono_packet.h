#pragma once
// Packet kernels of the segmented renderer (internal header): the brick-wise mono renderer
// (monoPacketBrick) and the multi-object renderer (multiPacket).
//
// The segments queued at one brick are marched 8 or 16 (AVX2) or 16 or 32 (AVX-512) at a time,
// one segment per SIMD lane; the wider of each pair keeps two vectors per value, so two halves'
// dependency chains overlap:
// every lane computes its sample position, cell, leaf visibility, the 8 + 32 voxel gather of the
// trilinear value and gradient, the transfer table lookup, Blinn-Phong shading and Eq. 1
// compositing with the very operations of kernels.h's scalar sampleObject() / classifyShade() /
// shadeInline() / compositeOver(), in the same order and without FMA contraction, so each lane
// produces the scalar code's bits. A lane whose segment leaves the brick, ends or terminates is
// refilled with the next queued segment, so lanes stay busy while the brick is in cache.
//
// Used when the CPU has AVX2 or AVX-512 F/BW/DQ/VL (checked once at run time) and the object
// qualifies (packetObject()); everything else runs the scalar path. The kernels are written once
// (packet_kernel.inc) and compiled per instruction set and width (packet_avx2.cpp,
// packet_avx2x2.cpp, packet_avx512.cpp, packet_avx512x2.cpp).
#include <cstddef>
#include <cstdint>
#include <vector>

#include <glm/glm.hpp>

#include "vobj/render/bricked_volume.h"
#include "vobj/render/gradient_records.h"
#include "vobj/render/kernels.h"
#include "vobj/render/visibility.h"

namespace vobj::render::detail {

struct MonoSeg {
  std::uint32_t pixel;
  std::int64_t k, kEnd;
};

// What the kernel reads of one object (built by packetObject()).
struct PacketObject {
  // 8: AVX2; 16: AVX-512, or AVX2 with two vectors per value where the CPU (or VOBJ_SIMD=avx2)
  // has no AVX-512; 32: AVX-512 with two vectors per value (packetKernelFor()).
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
  };
  std::vector<Region> regions;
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

// Lanes of the widest packet kernel this CPU runs: 32 (AVX-512 F, BW, DQ, VL), 16 (AVX2), 0
// (none). Environment VOBJ_SIMD=0: 0; VOBJ_SIMD=avx2: AVX2 only (16); VOBJ_SIMD=avx512: at most 16.
int packetLanesAvailable();
// Whether 16 lanes are the AVX-512 kernels (else the AVX2 ones with two vectors per value).
bool packetAvx512();
// True when packetLanesAvailable() > 0.
bool packetKernelAvailable();
// The lanes to run for a request (0: the widest available; 8 or 16: that kernel where the CPU has
// it and it is not wider than packetLanesAvailable()).
int packetLanes(int requested);

// Fills `out` for object `o` over `bricked` storage when the kernel handles it: integer
// shininess in [0, 1024] in every region, at most 8 lights, 32-bit offsets (voxels and labels),
// sample indices that fit in 31 bits. False: use the scalar path.
// `lanes` (8, 16 or 32) selects the kernels (packetLanes()); gradient records are added by useRecords().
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

// The per-sample work alone (render/kernel_bound.h): the kernel's own position(), shade() and
// Lanes::composite() with no traversal, over `o` (gradient records, one uniform region, 32^3
// bricks). BoundCase::streaming false: the rays of one brick cycle over 21 samples, cache
// resident; true: `bricks` bricks in storage order, 1024 rays along +x per brick, N at a time, 31
// samples each, the records streaming from memory. workLanes of the N lanes are working.
struct BoundCase {
  bool streaming = false;
  int workLanes = 0;
  bool prefetch = true;
  std::uint64_t steps = 0;  // resident
  glm::ivec3 bricks{1};     // streaming
};
struct BoundCounts {
  std::uint64_t steps = 0, shaded = 0;
  std::uint64_t recordSamples = 0;  // working-lane samples reconstructed from the records
  double seconds = 0.0;
  float sink = 0.0f;  // accumulated colour, so the work is not optimised away
};
void shadeBound(const PacketObject& o, const BoundCase& c, BoundCounts& out);

// The kernels of each instruction set and width (the dispatchers above call them by
// PacketObject::lanes and packetAvx512()): the same two entry points in each namespace.
#define VOBJ_PACKET_ENTRY_POINTS                                                                          \
  void monoPacketBrick(const PacketObject& o, const PacketRays& rays, const glm::ivec3& brick,          \
                       const std::uint32_t* queue, std::size_t count, PacketCounters& counters,         \
                       const PacketHooks& hooks);                                                       \
  void multiPacket(const PacketObject* const* objects, const std::size_t* objectIndex, int objectCount, \
                   const PacketRays& rays, const MultiSeg* segs, std::size_t count, PacketCounters* counters, \
                   const PacketHooks& hooks);                                                       \
  void shadeBound(const PacketObject& o, const BoundCase& c, BoundCounts& out);
namespace avx2 {
VOBJ_PACKET_ENTRY_POINTS
}  // namespace avx2
namespace avx2x2 {
VOBJ_PACKET_ENTRY_POINTS
}  // namespace avx2x2
namespace avx512 {
VOBJ_PACKET_ENTRY_POINTS
}  // namespace avx512
namespace avx512x2 {
VOBJ_PACKET_ENTRY_POINTS
}  // namespace avx512x2
#undef VOBJ_PACKET_ENTRY_POINTS

}  // namespace vobj::render::detail
