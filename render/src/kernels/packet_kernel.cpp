// The packet kernels' entry points (mono_packet.h): packet_kernel-inl.h compiled for every
// Highway target (foreach_target.h), and the choice of target, made once per process from what
// the CPU supports and VOBJ_SIMD, that HWY_DYNAMIC_DISPATCH then calls.
#include "kernels/mono_packet.h"

#undef HWY_TARGET_INCLUDE
#define HWY_TARGET_INCLUDE "kernels/packet_kernel.cpp"
#include "hwy/foreach_target.h"  // IWYU pragma: keep

#include "hwy/highway.h"
#include "kernels/packet_kernel-inl.h"

#if HWY_TARGET != HWY_SCALAR  // see packet_kernel-inl.h
HWY_BEFORE_NAMESPACE();
namespace vobj::render::detail::HWY_NAMESPACE {

// PacketObject::lanes selects one or two vectors per value (packetLanes()).
void MonoPacketBrick(const PacketObject& o, const PacketRays& rays, const glm::ivec3& brick,
                     const std::uint32_t* queue, std::size_t count, PacketCounters& counters,
                     const PacketHooks& hooks) {
  visitVoxelType(o.type, [&](auto tag) {
    using T = decltype(tag);
    if (o.lanes == kV)
      run<1, T>(o, rays, brick, queue, count, counters, hooks);
    else
      run<2, T>(o, rays, brick, queue, count, counters, hooks);
  });
}

void MultiPacket(const PacketObject* const* objects, const std::size_t* objectIndex, int objectCount,
                 const PacketRays& rays, const MultiSeg* segs, std::size_t count, PacketCounters* counters,
                 const PacketHooks& hooks) {
  if (objects[0]->lanes == kV)
    multi<1>(objects, objectIndex, objectCount, rays, segs, count, counters, hooks);
  else
    multi<2>(objects, objectIndex, objectCount, rays, segs, count, counters, hooks);
}

int VectorLanes() {
  return kV;
}

}  // namespace vobj::render::detail::HWY_NAMESPACE
HWY_AFTER_NAMESPACE();
#else
namespace vobj::render::detail::HWY_NAMESPACE {
void MonoPacketBrick(const PacketObject&, const PacketRays&, const glm::ivec3&, const std::uint32_t*,
                     std::size_t, PacketCounters&, const PacketHooks&) {}
void MultiPacket(const PacketObject* const*, const std::size_t*, int, const PacketRays&, const MultiSeg*,
                 std::size_t, PacketCounters*, const PacketHooks&) {}
int VectorLanes() {
  return 0;
}
}  // namespace vobj::render::detail::HWY_NAMESPACE
#endif

#if HWY_ONCE
#include <cctype>
#include <cstdlib>
#include <string>

#include "vobj/core/error.h"

namespace vobj::render::detail {

HWY_EXPORT(MonoPacketBrick);
HWY_EXPORT(MultiPacket);
HWY_EXPORT(VectorLanes);

namespace {

// Highway's name of a target bit, lower case ("avx3", "avx2", "sse4", "emu128", "neon", ...).
std::string targetName(std::int64_t bit) {
  std::string s = hwy::TargetName(bit);
  for (char& c : s) c = char(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

// Targets the packet kernels may run on: compiled here, supported by this CPU, allowed by
// VOBJ_SIMD. Unset: every such target but the emulated ones (EMU128 and SCALAR run the
// Highway kernels in plain C++; the scalar kernel is faster there). VOBJ_SIMD=NAME (a Highway
// target, "avx512" for AVX3): NAME and the targets below it; "emu128": the emulated target only;
// "0" or "scalar": none.
struct Choice {
  std::int64_t allowed = 0;  // bit mask; 0: the scalar kernel only
  std::int64_t target = 0;   // the best allowed target (what HWY_DYNAMIC_DISPATCH calls), or 0
  int vectorLanes = 0;
};
const Choice& choice() {
  static const Choice c = [] {
    constexpr std::int64_t kEmulated = HWY_EMU128 | HWY_SCALAR;
    const std::int64_t available = hwy::SupportedTargets() & HWY_TARGETS;
    std::int64_t allowed = available & ~kEmulated;
    if (const char* env = std::getenv("VOBJ_SIMD"); env && *env) {
      std::string want = env;
      for (char& ch : want) ch = char(std::tolower(static_cast<unsigned char>(ch)));
      if (want == "avx512") want = "avx3";
      if (want == "0" || want == "scalar") {
        allowed = 0;
      } else {
        std::int64_t bit = 0;
        std::string names;
        for (std::int64_t b = 1; b > 0 && b <= HWY_SCALAR; b <<= 1) {
          if (!(HWY_TARGETS & b)) continue;
          names += (names.empty() ? "" : ", ") + targetName(b);
          if (targetName(b) == want) bit = b;
        }
        if (bit == 0)
          throw ArgumentError("VOBJ_SIMD=" + std::string(env) +
                              ": expected 0, scalar, avx512 or one of the compiled targets (" + names + ")");
        // Lower bits are the better targets of an architecture.
        allowed = available & ~(bit - 1) & ((bit & kEmulated) ? bit : ~kEmulated);
      }
    }
    Choice r;
    r.allowed = allowed;
    if (allowed) {
      r.target = allowed & -allowed;
      hwy::GetChosenTarget().Update(allowed);
      r.vectorLanes = HWY_DYNAMIC_DISPATCH(VectorLanes)();
    }
    return r;
  }();
  return c;
}

}  // namespace

int packetLanesAvailable() {
  return 2 * choice().vectorLanes;
}

bool packetKernelAvailable() {
  return choice().target != 0;
}

int packetLanes(int requested) {
  const int v = choice().vectorLanes;
  return requested == v ? v : 2 * v;
}

std::string packetTargetName() {
  return choice().target ? targetName(choice().target) : "scalar";
}

std::string packetTargets() {
  std::string s = "Highway " + std::to_string(HWY_MAJOR) + "." + std::to_string(HWY_MINOR) + "." +
                  std::to_string(HWY_PATCH) + ":";
  for (std::int64_t b = 1; b > 0 && b <= HWY_SCALAR; b <<= 1) {
    if (!(HWY_TARGETS & b)) continue;
    s += " " + targetName(b);
    if (b == choice().target) s += " (chosen)";
    if (!(hwy::SupportedTargets() & b)) s += " (not on this CPU)";
  }
  return s;
}

void monoPacketBrick(const PacketObject& o, const PacketRays& rays, const glm::ivec3& brick,
                     const std::uint32_t* queue, std::size_t count, PacketCounters& counters,
                     const PacketHooks& hooks) {
  HWY_DYNAMIC_DISPATCH(MonoPacketBrick)(o, rays, brick, queue, count, counters, hooks);
}

void multiPacket(const PacketObject* const* objects, const std::size_t* objectIndex, int objectCount,
                 const PacketRays& rays, const MultiSeg* segs, std::size_t count, PacketCounters* counters,
                 const PacketHooks& hooks) {
  HWY_DYNAMIC_DISPATCH(MultiPacket)(objects, objectIndex, objectCount, rays, segs, count, counters, hooks);
}

}  // namespace vobj::render::detail
#endif  // HWY_ONCE
