#pragma once
// The paper's method (Grimm et al. 2004, section 3): per ray, conservative per-object intervals
// from each object's visibility octree cut the ray into empty, mono-object and multi-object
// segments (segmentation.h). Mono segments of an object are marched brick by brick over its
// source's bricked layout, bricks taken in visibility (front-to-back) order so that a brick stays
// in cache while every segment through it advances; multi segments are marched per ray, sampling
// only the objects active there. Same sampling grid and kernels as ReferenceRenderer.
//
// Early ray termination and compositing: segments of a ray are processed in depth order in
// "waves" (wave w holds the w-th segment of every ray), each segment starting from the ray's
// accumulated colour, which is the over operator applied to the segments in depth order. The
// termination test therefore sees exactly the opacity the reference sees at the same sample, and
// rays that terminated skip their remaining segments: the image equals the reference's to float
// round-off for any earlyTermination threshold, not just within 1 - threshold.
//
// Kernels: mono and multi segments of qualifying objects run packet kernels on Google Highway
// vectors (render/src/kernels/mono_packet.h; AVX-512: 32 rays per step as two vectors of 16, AVX2: 16)
// with the scalar kernels' float operations lane by lane, so the image is the same bits either way
// (SegmentedOptions::simd, simdLanes, VOBJ_SIMD).
//
// Work: vobj::parallelFor over screen tiles; inside a tile the waves, mono renderers (one per
// object) and the multi renderer run in turn. Every pixel is computed by one thread in a fixed
// order, so the image is bit-identical for any thread count.
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "vobj/render/accel/visibility.h"
#include "vobj/render/renderers/renderer.h"

namespace vobj::render {

struct SegmentedOptions {
  // Bricks of brickSize^3 voxels. 32: with the packet kernel the fastest of 8, 16 and 32 in every
  // view of `vobj bench layout` (docs/performance.md, "Where the time of a frame goes").
  int brickSize = 32;
  int leafSize = 4;   // octree leaves of leafSize^3 cells
  int tileSize = 32;  // screen tile edge in pixels
  enum class Traversal { BrickWise, PerRay };
  Traversal traversal = Traversal::BrickWise;  // mono segments
  enum class Layout { Bricked, Linear };
  Layout layout = Layout::Bricked;  // voxel addressing of every sample
  bool skipEmpty = true;            // false: intervals are intersect()'s, every grid sample taken
  // Brick-wise mono segments reconstruct from per-brick corner records and skip cells the cell
  // invisibility cache finds transparent (render/src/kernels/brick_cache.h); false: every sample gathers
  // its voxels like the reference. Same image either way.
  bool brickCache = false;
  // Brick-wise mono segments and multi segments of qualifying objects run the packet kernels
  // (render/src/kernels/mono_packet.h) on the best Highway target of this CPU: AVX-512 (32 lanes as two
  // vectors), AVX2 (16), SSE4 or NEON (8). Environment VOBJ_SIMD=avx2 (or another target name)
  // limits the target, VOBJ_SIMD=0 turns them off. Same image.
  bool simd = true;
  // 0: the widest kernel (two vectors per value); one vector's lanes (16 on AVX-512, 8 on AVX2):
  // one vector per value.
  int simdLanes = 0;

  // The packet kernel reads interior cells' values and gradients from per-voxel gradient records
  // (render/accel/gradient_records.h: 8 bytes per voxel) where the source has them (8/16-bit voxels whose
  // central differences fit 16 bits). Same image. A brick's records are filled when a mono segment
  // enters it in a frame after the first that used it (a multi segment likewise), at most
  // recordBricksPerFrame bricks a frame, while the memory budget allows: filling a brick's records
  // costs more than the samples one image takes there (they save about a tenth of a mono sample's
  // time), so interactive frames take them on gradually and a single image pays for none.
  bool gradientRecords = true;
  int recordBricksPerFrame = 64;  // 0: no limit
  // Fill every brick's records the first time a frame uses it (that frame pays for them all).
  bool recordsFromFirstUse = false;
  // Budget for the derived brick data of all sources of the process (bricked voxels, gradient
  // records; brick_slots.h), bytes; 0: defaultMemoryBudget() (half the machine's memory). Before a
  // frame, least-recently-used bricks the frame does not need are evicted to make room for the
  // bricks it does; records are filled only within the budget; an object whose bricked voxels do
  // not fit samples the source's own (linear) voxels with the scalar kernel. Same image always.
  std::size_t memoryBudgetBytes = 0;
};

// One sampleObject() call, recorded when a recorder is set (tests).
struct SampleRecord {
  int x = 0, y = 0;
  int object = 0;  // scene object index
  std::int64_t k = 0;
  bool operator<(const SampleRecord& o) const {
    return y != o.y ? y < o.y : x != o.x ? x < o.x : object != o.object ? object < o.object : k < o.k;
  }
  bool operator==(const SampleRecord& o) const = default;
};

class SegmentedRenderer : public Renderer {
 public:
  explicit SegmentedRenderer(SegmentedOptions options = {});
  std::string name() const override { return "segmented"; }
  // RenderStats: rays, samples, monoSamples, multiSamples, samplesPerObject, earlyTerminations;
  // counters mono_segments, multi_segments, mono_length, multi_length (samples of the segments),
  // bricks_skipped (bricks a mono segment jumped over), nodes_skipped (invisible octree nodes
  // jumped over by the segmentation), leaf_samples_skipped (grid samples inside a segment whose
  // leaf is invisible), contributing_samples (non-zero alpha: classified and
  // shaded), packet_brick_passes, packet_steps, packet_shade_calls (mono packet steps with a working
  // lane: one shade() call each, a fixed cost whatever its lanes), packet_multi_groups, packet_record_samples
  // (packet-kernel samples read from GradientRecords), packet_lanes (lanes of the packet
  // kernel that ran, 0 none), visibility_builds, waves, tiles, threads; bricks_needed (bricks of
  // the objects' sources a visible octree node or its neighbour lies in), bricks_filled (bricks
  // filled by this frame: of the needed ones, and every brick of a source taken into bricks alone),
  // record_bricks_filled (gradient-record bricks filled by this frame), bricks_evicted,
  // linear_objects (objects whose bricks did not fit the budget), single_copy_sources (sources
  // whose bricks hold all their voxels, the source's own copy out of memory: with
  // DataSource::singleCopy(), once the needed bricks exceed half of a source), derived_bytes and
  // derived_peak_bytes (brick data of the process now and at most), memory_budget_bytes,
  // peak_rss_bytes (the process's peak resident memory); phaseMs prepare and its parts
  // prepare_octrees (min/max octrees built for sources new to the renderer), prepare_visibility
  // (brick and leaf visibility of new classifications), prepare_bricks (filling the needed
  // bricks), prepare_packets (packet-kernel set-up, records checked), march (wall time),
  // segmentation, mono, multi, compositing (CPU time of the worker threads summed over tiles,
  // divided by the thread count, so time lost to other processes on a shared machine is not
  // counted).
  Image render(const Scene& scene, RenderStats* stats = nullptr) override;

  // Whether this CPU runs the packet kernels (a Highway SIMD target; SegmentedOptions::simd).
  // Throws ArgumentError for a VOBJ_SIMD that names no compiled target.
  static bool packetKernelAvailable();
  // Lanes of the widest packet kernel this CPU runs (32 AVX-512, 16 AVX2, 8 on 128-bit targets,
  // 0 none) and its name: the Highway target's ("avx3-packet", "avx2-packet", ...; "scalar").
  static int packetLanesAvailable();
  static std::string packetKernelName();
  // The Highway targets compiled in, those this CPU lacks marked (`vobj about`).
  static std::string packetTargets();

  const SegmentedOptions& options() const { return options_; }
  // Per-object visibility structures computed so far by this renderer (rebuild counter).
  std::uint64_t visibilityBuildCount() const { return cache_.buildCount(); }
  // Debug hook: when set, every sampleObject() call of the next renders is appended (unsorted).
  void setSampleRecorder(std::vector<SampleRecord>* out) { recorder_ = out; }

 private:
  SegmentedOptions options_;
  VisibilityCache cache_;
  std::vector<SampleRecord>* recorder_ = nullptr;
};

}  // namespace vobj::render
