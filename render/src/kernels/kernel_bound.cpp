// measureKernelBound() (kernel_bound.h): the data of a case, then the packet kernels'
// shadeBound() (kernel_bound_packet.cpp) for the widest kernel this CPU runs.
#include "vobj/render/kernels/kernel_bound.h"

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include "vobj/core/error.h"
#include "vobj/render/renderers/segmented_renderer.h"
#include "kernels/kernel_bound_packet.h"

namespace vobj::render {

void checkKernelBoundCase(const KernelBoundCase& c) {
  const int lanes = detail::packetLanesAvailable();
  if (c.workLanes < 0 || (lanes > 0 && c.workLanes > lanes))
    throw ArgumentError("working lanes " + std::to_string(c.workLanes) + " outside 0.." + std::to_string(lanes));
  if (c.streaming && (c.bricksX < 1 || c.bricksY < 1 || c.bricksZ < 1 || double(c.bricksX) * c.bricksY * c.bricksZ > 4096.0))
    throw ArgumentError("streaming volume of " + std::to_string(c.bricksX) + " x " + std::to_string(c.bricksY) + " x " +
                        std::to_string(c.bricksZ) + " bricks: 1 to 4096 bricks of 32^3");
}

KernelBoundResult measureKernelBound(const KernelBoundCase& c) {
  checkKernelBoundCase(c);
  KernelBoundResult res;
  res.kernel = SegmentedRenderer::packetKernelName();
  res.lanes = detail::packetLanesAvailable();
  if (res.lanes == 0) return res;
  constexpr int B = 32;
  const glm::ivec3 bricks = c.streaming ? glm::ivec3(c.bricksX, c.bricksY, c.bricksZ) : glm::ivec3(1);
  const glm::ivec3 dims = bricks * B;
  const std::size_t n = std::size_t(dims.x) * std::size_t(dims.y) * std::size_t(dims.z);
  // CT-like values and central differences in brick-major order (any values in range will do:
  // every cell of the rays is interior, so the kernel reads the records only).
  std::mt19937 rng(7);
  std::uniform_int_distribution<int> value(-900, 1500), grad(-300, 300);
  std::vector<std::int16_t> records(4 * n);
  for (std::size_t i = 0; i < n; ++i) {
    records[4 * i] = std::int16_t(value(rng));
    for (std::size_t k = 1; k < 4; ++k) records[4 * i + k] = std::int16_t(grad(rng));
  }
  res.recordMiB = double(records.size() * sizeof(std::int16_t)) / double(1 << 20);
  // Small non-zero opacity everywhere: every working lane composites at every step.
  std::vector<glm::vec4> table(4096);
  for (std::size_t i = 0; i < table.size(); ++i)
    table[i] = glm::vec4(0.8f, 0.6f, 0.5f, 0.002f + 0.01f * float(i % 7) / 7.0f);
  FrameLights lights;
  lights.lights.push_back({true, glm::vec3(0.0f, 0.0f, 1.0f), glm::vec3(1.0f)});

  detail::PacketObject o;
  o.lanes = res.lanes;
  o.type = VoxelType::Int16;
  o.voxels = records.data();  // not read: every cell of the rays is interior (recordSamples)
  o.brickShift = 5;
  o.brickStride = glm::ivec3(B * B * B, B * B * B * bricks.x, B * B * B * bricks.x * bricks.y);
  o.dims = dims;
  o.skip = false;
  o.records = records.data();
  o.regions.push_back({table.data(), int(table.size()), -1024.0f, 1.0f, Material{}});  // default material
  o.shading = true;
  o.lights = &lights;

  detail::BoundCase bc;
  bc.streaming = c.streaming;
  bc.workLanes = c.workLanes;
  bc.prefetch = c.prefetch;
  bc.steps = c.steps;
  bc.bricks = bricks;
  detail::BoundCounts warm;
  detail::BoundCase warmCase = bc;
  warmCase.steps = std::max<std::uint64_t>(1, c.steps / 20);
  if (!c.streaming) detail::shadeBound(o, warmCase, warm);
  for (int r = 0; r < std::max(1, c.runs); ++r) {
    detail::BoundCounts out;
    detail::shadeBound(o, bc, out);
    res.finite = res.finite && std::isfinite(out.sink);
    if (r == 0 || out.seconds < res.seconds) {
      res.seconds = out.seconds;
      res.steps = out.steps;
      res.shadedSamples = out.shaded;
      res.recordSamples = out.recordSamples;
    }
  }
  return res;
}

}  // namespace vobj::render
