#pragma once
// The per-sample work of the packet kernels alone, for `vobj bench bound` (render/kernels/kernel_bound.h;
// internal header): the kernels' own position(), shade() and Lanes::composite() of
// packet_kernel-inl.h with no traversal, compiled per Highway target in kernel_bound_packet.cpp,
// apart from the production kernels.
#include <cstdint>

#include <glm/glm.hpp>

#include "kernels/mono_packet.h"

namespace vobj::render::detail {

// Over `o` (gradient records, one uniform region, 32^3 bricks). streaming false: the rays of one
// brick cycle over 21 samples, cache resident; true: `bricks` bricks in storage order, 1024 rays
// along +x per brick, N at a time, 31 samples each, the records streaming from memory. workLanes
// of the N lanes are working.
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
// With the target packetKernelAvailable() chose and o.lanes lanes.
void shadeBound(const PacketObject& o, const BoundCase& c, BoundCounts& out);

}  // namespace vobj::render::detail
