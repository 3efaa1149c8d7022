#pragma once
// The per-sample work of the segmented renderer's packet kernel alone (`vobj bench bound`,
// docs/performance.md, "Where the time of a frame goes"): the kernel's own reconstruction from gradient
// records, classification, Blinn-Phong shading and Eq. 1 compositing, for every lane at every step, with no
// traversal, no empty space, no leaf test, no lane refill and no segment queue. Whatever a traversal does,
// mono segments cannot take shaded samples faster than this on the same CPU.
#include <cstdint>
#include <string>

namespace vobj::render {

struct KernelBoundCase {
  // false: one ray per lane inside one 32^3 brick, cache resident. true: the records of a volume
  // of bricksX x bricksY x bricksZ bricks of 32^3 (by default 512 x 512 x 128 voxels, 256 MiB),
  // traversed brick by brick with 1024 rays along +x per brick, as at 512x512 on a 512^2 CT.
  bool streaming = false;
  int workLanes = 0;           // working lanes of each call (0: all); the others are masked out
  bool prefetch = true;        // streaming: the kernel's software prefetch
  std::uint64_t steps = 4000000;  // resident: kernel calls
  int bricksX = 16, bricksY = 16, bricksZ = 4;  // streaming
  int runs = 3;                // best of
};

struct KernelBoundResult {
  std::string kernel;  // SegmentedRenderer::packetKernelName(); "scalar": no packet kernel, nothing run
  int lanes = 0;
  std::uint64_t steps = 0, shadedSamples = 0;  // of the best run
  std::uint64_t recordSamples = 0;              // samples read from the gradient records (all of them)
  double seconds = 0.0;                         // best run
  double recordMiB = 0.0;                       // gradient records the case reads
  bool finite = true;                           // the composited colour stayed finite
  double shadedPerSecond() const { return seconds > 0.0 ? double(shadedSamples) / seconds : 0.0; }
  double nsPerCall() const { return steps ? seconds * 1e9 / double(steps) : 0.0; }
};

// Throws ArgumentError for workLanes outside 0..lanes of the widest packet kernel, or a streaming
// volume outside 1..4096 bricks (each axis at least 1).
void checkKernelBoundCase(const KernelBoundCase& c);

// Runs one case on the calling thread with the widest packet kernel this CPU runs (VOBJ_SIMD
// applies), after checkKernelBoundCase(); without a packet kernel it runs nothing (lanes 0).
KernelBoundResult measureKernelBound(const KernelBoundCase& c);

}  // namespace vobj::render
