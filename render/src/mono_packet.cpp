// Packet kernels of the segmented renderer (mono_packet.h): which instruction set runs them,
// what of an object they read, and the dispatch to the kernels compiled per instruction set
// (packet_avx2.cpp, packet_avx2x2.cpp, packet_avx512.cpp, packet_avx512x2.cpp, all from
// packet_kernel.inc).
#include "mono_packet.h"

#include <algorithm>
#include <cstdlib>
#include <cstring>

namespace vobj::render::detail {

namespace {

// What the CPU has, limited by VOBJ_SIMD (read once): 0 none, 1 AVX2, 2 AVX2 and AVX-512
// F/BW/DQ/VL; `cap16` true when VOBJ_SIMD=avx512 asks for at most 16 lanes.
struct Isa {
  int level = 0;
  bool cap16 = false;
};
const Isa& isa() {
  static const Isa v = [] {
    Isa r;
#if defined(__x86_64__)
    __builtin_cpu_init();
    const bool avx2 = __builtin_cpu_supports("avx2") != 0;
    const bool avx512 = avx2 && __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512bw") &&
                        __builtin_cpu_supports("avx512dq") && __builtin_cpu_supports("avx512vl");
    r.level = avx512 ? 2 : avx2 ? 1 : 0;
    const char* env = std::getenv("VOBJ_SIMD");
    if (env && std::strcmp(env, "0") == 0) r.level = 0;
    if (env && std::strcmp(env, "avx2") == 0) r.level = std::min(r.level, 1);
    if (env && std::strcmp(env, "avx512") == 0) r.cap16 = true;
#endif
    return r;
  }();
  return v;
}

}  // namespace

int packetLanesAvailable() {
  const Isa& i = isa();
  return i.level == 2 ? (i.cap16 ? 16 : 32) : i.level == 1 ? 16 : 0;
}

bool packetAvx512() { return isa().level == 2; }

bool packetKernelAvailable() { return packetLanesAvailable() > 0; }

int packetLanes(int requested) {
  const int best = packetLanesAvailable();
  return (requested == 8 || requested == 16) && best >= requested ? requested : best;
}

void monoPacketBrick(const PacketObject& o, const PacketRays& rays, const glm::ivec3& brick, const std::uint32_t* queue,
                     std::size_t count, PacketCounters& counters, const PacketHooks& hooks) {
  if (o.lanes == 32)
    avx512x2::monoPacketBrick(o, rays, brick, queue, count, counters, hooks);
  else if (o.lanes == 16 && packetAvx512())
    avx512::monoPacketBrick(o, rays, brick, queue, count, counters, hooks);
  else if (o.lanes == 16)
    avx2x2::monoPacketBrick(o, rays, brick, queue, count, counters, hooks);
  else
    avx2::monoPacketBrick(o, rays, brick, queue, count, counters, hooks);
}

void multiPacket(const PacketObject* const* objects, const std::size_t* objectIndex, int objectCount,
                 const PacketRays& rays, const MultiSeg* segs, std::size_t count, PacketCounters* counters,
                 const PacketHooks& hooks) {
  if (objects[0]->lanes == 32)
    avx512x2::multiPacket(objects, objectIndex, objectCount, rays, segs, count, counters, hooks);
  else if (objects[0]->lanes == 16 && packetAvx512())
    avx512::multiPacket(objects, objectIndex, objectCount, rays, segs, count, counters, hooks);
  else if (objects[0]->lanes == 16)
    avx2x2::multiPacket(objects, objectIndex, objectCount, rays, segs, count, counters, hooks);
  else
    avx2::multiPacket(objects, objectIndex, objectCount, rays, segs, count, counters, hooks);
}

void shadeBound(const PacketObject& o, const BoundCase& c, BoundCounts& out) {
  if (o.lanes == 32)
    avx512x2::shadeBound(o, c, out);
  else if (o.lanes == 16 && packetAvx512())
    avx512::shadeBound(o, c, out);
  else if (o.lanes == 16)
    avx2x2::shadeBound(o, c, out);
  else
    avx2::shadeBound(o, c, out);
}

bool packetObject(const PreparedObject& o, const BrickedVolume& bricked, const ObjectVisibility& vis,
                  bool skipEmpty, const FrameLights& lights, int lanes, PacketObject& out) {
  if (lanes != 8 && lanes != 16 && lanes != 32) return false;
  out.lanes = lanes;
  if (o.regions.empty() || o.regions.size() > 65535) return false;
  if (bricked.offX32() == nullptr) return false;
  if (lights.lights.size() > 8) return false;
  out.regions.clear();
  for (const PreparedRegion& r : o.regions) {
    const float s = r.material.shininess;
    if (!(s >= 0.0f && s <= 1024.0f) || s != float(int(s))) return false;
    PacketObject::Region pr;
    pr.table = r.table.entries();
    pr.tableSize = r.table.size();
    pr.tableLo = r.table.domainLo();
    pr.tableScale = r.table.scale();
    pr.material = r.material;
    if (pr.tableSize < 2) {  // an empty table: lookup() gives 0; a two-entry zero table does too
      static const glm::vec4 transparent[2] = {glm::vec4(0.0f), glm::vec4(0.0f)};
      pr.table = transparent;
      pr.tableSize = 2;
      pr.tableLo = 0.0f;
      pr.tableScale = 0.0f;
    }
    out.regions.push_back(pr);
  }
  out.labelled = o.labels != nullptr;
  if (out.labelled) {
    const glm::ivec3 d = o.labelAccess.dims;
    if (double(d.x) * d.y * d.z >= double(1u << 31)) return false;
    out.labels = o.labelAccess;
    out.regionOfLabel = o.regionOfLabel.data();
    out.regionOfLabelSize = int(std::min<std::size_t>(o.regionOfLabel.size(), std::size_t(1) << 30));
  }
  out.type = bricked.type();
  out.voxels = bricked.data<std::byte>();
  const int b3 = 1 << (3 * bricked.brickShift());
  out.brickStride = {b3, bricked.bricks().x * b3, bricked.bricks().x * bricked.bricks().y * b3};
  out.dims = bricked.dims();
  out.leafBits = vis.leafBits();
  out.leafShift = vis.leafShift;
  out.leafNodes = vis.leafNodes;
  out.skip = skipEmpty;
  out.brickShift = bricked.brickShift();
  out.records = nullptr;
  out.slope = o.rescaleSlope;
  out.icpt = o.rescaleIntercept;
  out.shading = o.shading;
  out.gradientToWorld = o.gradientToWorld;
  out.lights = &lights;
  return true;
}

void useRecords(PacketObject& out, const GradientRecords& records) {
  out.records = records.data();  // null when not available
  out.recordsUnsigned = records.unsignedValue();
}

}  // namespace vobj::render::detail
