#include "vobj/render/renderers/segmented_renderer.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <ctime>
#include <memory>
#include <optional>
#include <queue>
#include <variant>

#include "vobj/core/error.h"
#include "vobj/core/parallel.h"
#include "vobj/render/accel/brick_octree.h"
#include "vobj/render/accel/brick_slots.h"
#include "vobj/render/accel/bricked_volume.h"
#include "vobj/render/accel/gradient_records.h"
#include "vobj/render/accel/segmentation.h"
#include "vobj/render/kernels/exact_boundaries.h"
#include "vobj/render/scene/validate.h"
#include "accel/huge_pages.h"
#include "kernels/brick_cache.h"
#include "kernels/mip.h"
#include "kernels/mono_packet.h"
#include "renderers/frame_settings.h"

namespace vobj::render {

namespace {

using Clock = std::chrono::steady_clock;
double msSince(Clock::time_point t) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t).count();
}

// Phase times are CPU time of the calling thread: on a shared machine a preempted worker does not
// inflate the mono / multi times from which `vobj bench layout` derives samples per second per core.
double threadCpuMs() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return double(ts.tv_sec) * 1e3 + double(ts.tv_nsec) * 1e-6;
}

using AnyAccessor =
    std::variant<std::monostate, BrickedAccessor<std::uint8_t>, BrickedAccessor<std::int16_t>,
                 BrickedAccessor<std::uint16_t>, BrickedAccessor<float>, LinearAccessor<std::uint8_t>,
                 LinearAccessor<std::int16_t>, LinearAccessor<std::uint16_t>, LinearAccessor<float>>;

AnyAccessor makeAccessor(const DataSource& src, const BrickedVolume* bricked) {
  const Volume& v = src.volume();
  if (!bricked)
    return visitVoxelType(v.type(), [&](auto tag) -> AnyAccessor { return LinearAccessor<decltype(tag)>(v); });
  return visitVoxelType(v.type(), [&](auto tag) -> AnyAccessor { return BrickedAccessor<decltype(tag)>(*bricked); });
}

struct FrameObject {
  PreparedObject prep;
  std::shared_ptr<const ObjectVisibility> vis;
  AnyAccessor acc;
  int brickShift = 0;
  glm::ivec3 bricks{0};
  // Visibility order of bricks: perspective rays move away from the eye on every axis, so the
  // Manhattan distance in bricks from the eye's brick grows along every ray; orthographic rays
  // share one direction, so sum(sign(d) * brick) grows. Bricks of equal key never follow each
  // other on a ray.
  bool perspective = true;
  glm::i64vec3 eyeBrick{0};
  glm::i64vec3 sign{0};
  std::int64_t key(const glm::ivec3& b) const {
    const glm::i64vec3 x(b);
    if (perspective) {
      const glm::i64vec3 d = glm::abs(x - eyeBrick);
      return d.x + d.y + d.z;
    }
    return sign.x * x.x + sign.y * x.y + sign.z * x.z;
  }
  // Compositing::Mip: the object is defined at its maximum's one sample per ray (detail::mipScan
  // in the segmentation, with mipPrep), where its projected contribution is composited.
  bool mip = false;
  PreparedObject mipPrep;
  // The bricked voxels (null: the source's linear voxels) and, when the packet kernel may read
  // them, the lazily filled gradient records.
  const BrickedVolume* bricked = nullptr;
  const GradientRecords* records = nullptr;
  // Every visible brick and its high-side neighbours have their records (checked, and stamped as
  // used, before the frame): segments read them without asking brick by brick.
  bool recordsComplete = false;
  // Packet kernel (mono_packet.h) for this object's brick-wise mono segments, when it qualifies:
  // reading the records (packetObject, when `records`) or gathering voxels (packetPlain).
  bool packet = false;
  detail::PacketObject packetObject, packetPlain;
  std::uint32_t brickIndex(const glm::ivec3& b) const {
    return std::uint32_t(b.x + bricks.x * (b.y + bricks.y * b.z));
  }
};

struct Frame : detail::FrameSettings {
  std::vector<FrameObject> objects;
  SegmentedOptions options;
  bool record = false;
  std::uint32_t frame = 0;  // FrameLease::frame(): the stamp of the bricks this frame uses
  std::size_t budget = SIZE_MAX;
  // Preparation's counts (RenderStats counters).
  std::uint64_t bricksNeeded = 0, bricksFilled = 0, bricksEvicted = 0, linearObjects = 0, singleCopySources = 0;
  double bricksMs = 0.0, octreesMs = 0.0, visibilityMs = 0.0, packetMs = 0.0;
  // Record bricks this frame may still fill (SegmentedOptions::recordBricksPerFrame); null: any.
  std::unique_ptr<std::atomic<std::int64_t>> recordQuota;
};

// Every counter of a tile: its TileStats member and its name in RenderStats::counters (nullptr:
// reported in a RenderStats field of its own). All are summed over the tiles of a frame, so a new
// counter is one line here.
#define VOBJ_SEGMENTED_COUNTERS(X)                 \
  X(monoSamples, nullptr)                          \
  X(multiSamples, nullptr)                         \
  X(earlyTerminations, nullptr)                    \
  X(monoSegments, "mono_segments")                 \
  X(multiSegments, "multi_segments")               \
  X(monoLength, "mono_length")                     \
  X(multiLength, "multi_length")                   \
  X(bricksSkipped, "bricks_skipped")               \
  X(nodesSkipped, "nodes_skipped")                 \
  X(leafSkipped, "leaf_samples_skipped")           \
  X(cellSkipped, "cell_samples_skipped")           \
  X(cellsClassified, "cells_classified")           \
  X(cornersComputed, "corners_computed")           \
  X(packetBricks, "packet_brick_passes")           \
  X(packetSteps, "packet_steps")                   \
  X(packetShadeCalls, "packet_shade_calls")        \
  X(packetMultiGroups, "packet_multi_groups")      \
  X(recordSamples, "packet_record_samples")        \
  X(recordBricksFilled, "record_bricks_filled")    \
  X(mipSamples, "mip_samples")                     \
  X(shaded, "contributing_samples")

struct TileStats {
#define VOBJ_COUNTER_MEMBER(member, name) std::uint64_t member = 0;
  VOBJ_SEGMENTED_COUNTERS(VOBJ_COUNTER_MEMBER)
#undef VOBJ_COUNTER_MEMBER
  std::uint64_t waves = 0;  // of a frame: the most of any tile
  // Worker CPU time per phase.
  double segmentationMs = 0, monoMs = 0, multiMs = 0, compositingMs = 0;
  std::vector<std::uint64_t> perObject;
  std::vector<SampleRecord> records;

  void add(const TileStats& o) {
#define VOBJ_COUNTER_ADD(member, name) member += o.member;
    VOBJ_SEGMENTED_COUNTERS(VOBJ_COUNTER_ADD)
#undef VOBJ_COUNTER_ADD
    waves = std::max(waves, o.waves);
    segmentationMs += o.segmentationMs;
    monoMs += o.monoMs;
    multiMs += o.multiMs;
    compositingMs += o.compositingMs;
  }
  // The named counters, in table order.
  std::vector<std::pair<std::string, double>> named() const {
    std::vector<std::pair<std::string, double>> out;
#define VOBJ_COUNTER_NAMED(member, name) \
  if (const char* n = name) out.emplace_back(n, double(member));
    VOBJ_SEGMENTED_COUNTERS(VOBJ_COUNTER_NAMED)
#undef VOBJ_COUNTER_NAMED
    return out;
  }
};

using detail::MonoSeg;

struct TileScratch {
  std::vector<ObjectRay> objRays;  // pixel * objects + object
  std::vector<BoundarySteps> steps;     // like objRays, with exact boundaries
  std::vector<std::int64_t> singles;    // a ray's boundary samples (segmentRay())
  std::vector<detail::MipHit> mipHits;  // pixel * objects + object, for MIP objects
  std::vector<std::int64_t> kf, kl;
  std::vector<RaySegment> segs;
  std::vector<std::uint16_t> pool;
  std::vector<std::uint32_t> segBegin, segCount;
  std::vector<glm::vec4> acc;
  std::vector<std::uint8_t> done;
  std::vector<glm::vec3> toViewer;
  std::vector<glm::ivec2> pixelXY;
  std::vector<std::uint32_t> segPixel;  // segment index -> its pixel
  std::vector<std::vector<MonoSeg>> mono;  // per object, the current wave
  std::vector<std::uint32_t> multi;        // segment indices of the current wave
  std::vector<std::vector<std::uint32_t>> queues;
  std::vector<std::pair<std::int64_t, std::uint32_t>> heap;
  std::vector<glm::ivec3> queuedBrick;
  detail::BrickCache cache;
};

// What every stage of a tile works on, and the sample steps they share.
struct TileContext {
  const Frame& f;
  TileScratch& s;
  TileStats& st;
  std::size_t nObj;

  const ObjectRay& objRay(std::uint32_t pixel, std::size_t a) const { return s.objRays[pixel * nObj + a]; }

  void record(std::uint32_t pixel, std::size_t a, std::int64_t k) {
    SampleRecord r;
    r.x = s.pixelXY[pixel].x;
    r.y = s.pixelXY[pixel].y;
    r.object = f.objects[a].prep.index;
    r.k = k;
    st.records.push_back(r);
  }

  // Samples object a at sample k of pixel's ray and composites it; true when it contributed.
  // Counts (and, in tests, records) one sample of object a.
  void counted(std::size_t a, std::uint32_t pixel, std::int64_t k) {
    ++st.perObject[a];
    if (f.record) record(pixel, a, k);
  }

  // `steps`: a boundary sample's step length (exact boundaries), else null.
  template <class Acc>
  bool sample(std::size_t a, const Acc& acc, std::uint32_t pixel, const glm::vec3& p, std::int64_t k,
              const float* steps = nullptr) {
    counted(a, pixel, k);
    glm::vec4 c;
    const PreparedObject& o = f.objects[a].prep;
    if (!(o.preIntegrated ? sampleObjectPreIntegrated(o, acc, objRay(pixel, a), k, f.stepMm, s.toViewer[pixel],
                                                      f.lights, c)
                          : sampleObject(o, acc, p, s.toViewer[pixel], f.lights, c)))
      return false;
    if (steps && !shortenStep(c, *steps)) return false;
    compositeOver(s.acc[pixel], c);
    ++st.shaded;
    return true;
  }
  // Early ray termination, tested like the reference: after every object at a grid sample.
  bool terminated(std::uint32_t pixel) {
    if (!(s.acc[pixel].a >= f.earlyTermination)) return false;
    s.done[pixel] = 1;
    ++st.earlyTerminations;
    return true;
  }

  // Whether the gradient records a packet kernel reads in brick b are there: the records of b and
  // of its neighbours on the high side (a cell's corners reach one voxel further), filled now
  // when missing and the budget allows.
  bool recordsReady(const FrameObject& o, const glm::ivec3& b) {
    for (int dz = 0; dz < 2; ++dz)
      for (int dy = 0; dy < 2; ++dy)
        for (int dx = 0; dx < 2; ++dx) {
          const glm::ivec3 c = b + glm::ivec3(dx, dy, dz);
          if (c.x >= o.bricks.x || c.y >= o.bricks.y || c.z >= o.bricks.z) continue;
          bool filled = false;
          const std::int64_t bi = o.brickIndex(c);
          if (!o.records->brickUsable(bi) && !f.options.recordsFromFirstUse) {
            // Gradually: a brick some earlier frame used, and at most so many per frame.
            const BrickSlots* slots = o.records->slots();
            if (slots && !slots->usedBefore(bi, f.frame)) return false;
            if (f.recordQuota && f.recordQuota->fetch_sub(1, std::memory_order_relaxed) <= 0) return false;
          }
          const bool ok = o.records->ensure(bi, f.frame, f.budget, &filled);
          st.recordBricksFilled += filled ? 1 : 0;
          if (!ok) return false;
        }
    return true;
  }

  // Whether sample indices [k0, k1] fit the packet kernels' 32-bit lanes (also as the half-step
  // indices 2k + 1 of pre-integration).
  static bool fitsLanes(std::int64_t k0, std::int64_t k1) { return k0 >= 0 && k1 < (std::int64_t(1) << 30) - 1; }

  // The tile's rays as the packet kernels see them (object: the mono kernel's object index).
  detail::PacketRays packetRays(std::size_t object) {
    detail::PacketRays rays;
    rays.objRays = s.objRays.data();
    rays.stride = nObj;
    rays.object = object;
    rays.acc = s.acc.data();
    rays.toViewer = s.toViewer.data();
    rays.done = s.done.data();
    rays.segs = s.mono[object].data();
    rays.stepMm = f.stepMm;
    rays.earlyTermination = f.earlyTermination;
    return rays;
  }
};

// The mono renderers: each object's mono segments of the current wave, brick by brick in
// visibility order (or per ray, the layout benchmark's baseline).
struct MonoStage : TileContext {
  // Moves segment m to the first visible brick at or after its current sample and queues it
  // there; false when the segment has no visible brick left.
  bool place(const FrameObject& o, std::size_t a, MonoSeg& m) {
    const ObjectRay& r = objRay(m.pixel, a);
    const glm::ivec3 n = o.prep.dims;
    while (m.k <= m.kEnd) {
      const glm::ivec3 b = cellOf(samplePosition(r, m.k, f.stepMm), n) >> o.brickShift;
      if (!f.options.skipEmpty || o.vis->brickVisible(b.x, b.y, b.z)) {
        const std::uint32_t bi = o.brickIndex(b);
        auto& q = s.queues[bi];
        if (q.empty()) {
          s.heap.emplace_back(o.key(b), bi);
          std::push_heap(s.heap.begin(), s.heap.end(), std::greater<>());
          s.queuedBrick[bi] = b;
        }
        q.push_back(std::uint32_t(&m - s.mono[a].data()));
        return true;
      }
      ++st.bricksSkipped;
      const glm::ivec3 c0 = b << o.brickShift;
      m.k = exitSample(r, f.stepMm, m.k, m.kEnd, c0,
                       glm::min(c0 + glm::ivec3((1 << o.brickShift) - 1), n - 1), n);
    }
    return false;
  }

  // Brick-wise mono renderer: every queued segment advances through brick b, then moves on. Objects
  // the packet kernel takes run it; otherwise, with SegmentedOptions::brickCache, offset accessors
  // reconstruct from the brick's corner cache and skip the samples of cells the cell invisibility
  // cache finds transparent (brick_cache.h); both caches live for this call.
  template <class Acc>
  void monoBrick(const FrameObject& o, std::size_t a, const Acc& acc, const glm::ivec3& b,
                 std::vector<std::uint32_t>& q) {
    if (o.packet && monoPacket(o, a, b, q)) return;
    const glm::ivec3 n = o.prep.dims;
    const bool skip = f.options.skipEmpty;
    constexpr bool offsetAccessor = OffsetAccessor<Acc>;
    // The cell invisibility cache tests a sample's own cell; a pre-integrated sample also reads
    // its front and back values, so it takes the plain path.
    const bool cached = offsetAccessor && f.options.brickCache && !o.prep.preIntegrated &&
                        (1 << o.brickShift) <= detail::BrickCache::maxBrickSize;
    detail::BrickCache& cache = s.cache;
    if (cached) cache.begin(b, o.brickShift);
    const std::uint64_t cells0 = cache.cellsClassified, corners0 = cache.cornersComputed;
    for (const std::uint32_t idx : q) {
      MonoSeg& m = s.mono[a][idx];
      const ObjectRay& r = objRay(m.pixel, a);
      while (true) {
        const glm::vec3 p = samplePosition(r, m.k, f.stepMm);
        const glm::vec3 fl(detail::floorF(p.x), detail::floorF(p.y), detail::floorF(p.z));
        const glm::ivec3 fi(fl);
        const glm::ivec3 c = glm::clamp(fi, glm::ivec3(0), n - 1);  // cellOf(p, n)
        if ((c >> o.brickShift) != b) {
          place(o, a, m);
          break;
        }
        glm::ivec3 l;
        if (skip && !o.vis->leafVisible(c)) {
          ++st.leafSkipped;
        } else if (cached && cache.local(fi, l)) {
          const std::size_t ci = cache.cellIndex(l);
          std::uint8_t state = cache.cellState[ci];
          if (state == detail::BrickCache::Unknown) state = cache.classify(acc, *o.vis, l, ci, skip);
          if (state == detail::BrickCache::Invisible) {
            ++st.cellSkipped;
          } else {
            ++st.monoSamples;
            counted(a, m.pixel, m.k);
            const detail::v4f rec = cache.interpolate(l, p - fl);
            glm::vec4 col;
            if (classifyShade(
                    o.prep, p, rec[0], [&] { return 0.5f * glm::vec3(rec[1], rec[2], rec[3]); },
                    s.toViewer[m.pixel], f.lights, col)) {
              compositeOver(s.acc[m.pixel], col);
              ++st.shaded;
              if (terminated(m.pixel)) break;
            }
          }
        } else {
          ++st.monoSamples;
          if (sample(a, acc, m.pixel, p, m.k) && terminated(m.pixel)) break;
        }
        if (++m.k > m.kEnd) break;
      }
    }
    st.cellsClassified += cache.cellsClassified - cells0;
    st.cornersComputed += cache.cornersComputed - corners0;
  }

  // The packet kernel over brick b; false (nothing done) when a segment's sample indices do not
  // fit its 32-bit lanes.
  bool monoPacket(const FrameObject& o, std::size_t a, const glm::ivec3& b, std::vector<std::uint32_t>& q) {
    for (const std::uint32_t idx : q)
      if (!fitsLanes(s.mono[a][idx].k, s.mono[a][idx].kEnd)) return false;
    struct Ctx {
      MonoStage* tile;
      const FrameObject* o;
      std::size_t a;
    } ctx{this, &o, a};
    detail::PacketHooks hooks;
    hooks.ctx = &ctx;
    hooks.leave = [](void* c, std::uint32_t seg) {
      Ctx& x = *static_cast<Ctx*>(c);
      x.tile->place(*x.o, x.a, x.tile->s.mono[x.a][seg]);
    };
    if (f.record)
      hooks.record = [](void* c, std::uint32_t pixel, std::int64_t k) {
        Ctx& x = *static_cast<Ctx*>(c);
        x.tile->record(pixel, x.a, k);
      };
    detail::PacketCounters c;
    const bool records = o.records && (o.recordsComplete || recordsReady(o, b));
    detail::monoPacketBrick(records ? o.packetObject : o.packetPlain, packetRays(a), b, q.data(), q.size(), c,
                            hooks);
    st.perObject[a] += c.samples;
    st.monoSamples += c.samples;
    st.shaded += c.shaded;
    st.leafSkipped += c.leafSkipped;
    st.earlyTerminations += c.earlyTerminations;
    ++st.packetBricks;
    st.packetSteps += c.steps;
    st.packetShadeCalls += c.shadeCalls;
    st.recordSamples += c.recordSamples;
    return true;
  }

  // Per-ray mono renderer (the layout benchmark's baseline): the same skipping, one ray at a time.
  template <class Acc>
  void monoRay(const FrameObject& o, std::size_t a, const Acc& acc, MonoSeg& m) {
    const glm::ivec3 n = o.prep.dims;
    const bool skip = f.options.skipEmpty;
    const ObjectRay& r = objRay(m.pixel, a);
    glm::ivec3 last(-1);
    while (m.k <= m.kEnd) {
      const glm::vec3 p = samplePosition(r, m.k, f.stepMm);
      const glm::ivec3 c = cellOf(p, n);
      const glm::ivec3 b = c >> o.brickShift;
      if (b != last) {
        if (skip && !o.vis->brickVisible(b.x, b.y, b.z)) {
          ++st.bricksSkipped;
          const glm::ivec3 c0 = b << o.brickShift;
          m.k = exitSample(r, f.stepMm, m.k, m.kEnd, c0,
                           glm::min(c0 + glm::ivec3((1 << o.brickShift) - 1), n - 1), n);
          continue;
        }
        last = b;
      }
      if (!skip || o.vis->leafVisible(c)) {
        ++st.monoSamples;
        if (sample(a, acc, m.pixel, p, m.k) && terminated(m.pixel)) return;
      } else {
        ++st.leafSkipped;
      }
      ++m.k;
    }
  }

  void run(std::size_t a) {
    std::vector<MonoSeg>& segs = s.mono[a];
    if (segs.empty()) return;
    const FrameObject& o = f.objects[a];
    if (o.mip) {  // each segment is the maximum's one sample, scanned in the segmentation
      for (const MonoSeg& m : segs) {
        compositeOver(s.acc[m.pixel], s.mipHits[m.pixel * nObj + a].contribution);
        ++st.shaded;
        terminated(m.pixel);
      }
      return;
    }
    std::visit(
        [&](const auto& acc) {
          if constexpr (std::is_same_v<std::decay_t<decltype(acc)>, std::monostate>) {
            return;
          } else {
            if (f.options.traversal == SegmentedOptions::Traversal::PerRay) {
              for (MonoSeg& m : segs) monoRay(o, a, acc, m);
              return;
            }
            const std::size_t nb = std::size_t(o.bricks.x) * o.bricks.y * o.bricks.z;
            if (s.queues.size() < nb) s.queues.resize(nb);
            if (s.queuedBrick.size() < nb) s.queuedBrick.resize(nb);
            s.heap.clear();
            for (MonoSeg& m : segs) place(o, a, m);
            while (!s.heap.empty()) {
              std::pop_heap(s.heap.begin(), s.heap.end(), std::greater<>());
              const std::uint32_t bi = s.heap.back().second;
              s.heap.pop_back();
              // Segments leaving this brick go to bricks of larger key, never back here.
              monoBrick(o, a, acc, s.queuedBrick[bi], s.queues[bi]);
              s.queues[bi].clear();
            }
          }
        },
        o.acc);
  }
};

// The multi renderer: every multi segment of the current wave, each active object sampled and
// composited at every sample, in scene order.
struct MultiStage : TileContext {
  // Multi segments whose active objects all qualify for the packet kernel run it, grouped by their
  // list of active objects (a span of s.pool); taken[i] marks the segments s.multi[i] it ran (the
  // rest run the scalar loop below).
  struct MultiGroup {
    const std::uint16_t* active;
    std::uint32_t count;
    bool records;  // every active object reads its gradient records
    std::vector<detail::MultiSeg> segs;
  };
  // Whether object a's gradient records are there for every visible brick segment seg passes
  // (filled now where missing, within the budget).
  bool segmentRecords(std::size_t a, std::uint32_t pixel, const RaySegment& seg) {
    const FrameObject& o = f.objects[a];
    if (!o.records) return false;
    if (o.recordsComplete) return true;
    const ObjectRay& r = objRay(pixel, a);
    const glm::ivec3 n = o.prep.dims;
    for (std::int64_t k = seg.kBegin; k <= seg.kEnd;) {
      const glm::ivec3 b = cellOf(samplePosition(r, k, f.stepMm), n) >> o.brickShift;
      if ((!f.options.skipEmpty || o.vis->brickVisible(b.x, b.y, b.z)) && !recordsReady(o, b)) return false;
      const glm::ivec3 c0 = b << o.brickShift;
      k = exitSample(r, f.stepMm, k, seg.kEnd, c0, glm::min(c0 + glm::ivec3((1 << o.brickShift) - 1), n - 1), n);
    }
    return true;
  }
  void runPacket(std::vector<std::uint8_t>& taken, std::vector<MultiGroup>& groups) {
    taken.assign(s.multi.size(), 0);
    groups.clear();
    for (std::size_t i = 0; i < s.multi.size(); ++i) {
      const RaySegment& seg = s.segs[s.multi[i]];
      // A boundary sample of exact boundaries runs the scalar loop, which shortens its step.
      if (seg.single || seg.activeCount > 8 || !fitsLanes(seg.kBegin, seg.kEnd)) continue;
      const std::uint16_t* active = s.pool.data() + seg.activeBegin;
      bool ok = true;
      for (std::uint32_t j = 0; j < seg.activeCount; ++j) ok &= f.objects[active[j]].packet;
      if (!ok) continue;
      const std::uint32_t pixel = s.segPixel[s.multi[i]];
      bool records = true;
      for (std::uint32_t j = 0; j < seg.activeCount && records; ++j) records = segmentRecords(active[j], pixel, seg);
      auto g = std::find_if(groups.begin(), groups.end(), [&](const MultiGroup& x) {
        return x.count == seg.activeCount && x.records == records &&
               std::equal(active, active + seg.activeCount, x.active);
      });
      if (g == groups.end()) g = groups.insert(groups.end(), MultiGroup{active, seg.activeCount, records, {}});
      g->segs.push_back({s.segPixel[s.multi[i]], seg.kBegin, seg.kEnd});
      taken[i] = 1;
    }
    for (const MultiGroup& g : groups) {
      const detail::PacketObject* objs[8];
      std::size_t index[8];
      detail::PacketCounters counters[8];
      for (std::uint32_t j = 0; j < g.count; ++j) {
        objs[j] = g.records ? &f.objects[g.active[j]].packetObject : &f.objects[g.active[j]].packetPlain;
        index[j] = g.active[j];
      }
      struct Ctx {
        MultiStage* tile;
      } ctx{this};
      detail::PacketHooks hooks;
      hooks.ctx = &ctx;
      if (f.record)
        hooks.recordObject = [](void* c, std::uint32_t pixel, std::size_t object, std::int64_t k) {
          static_cast<Ctx*>(c)->tile->record(pixel, object, k);
        };
      detail::multiPacket(objs, index, int(g.count), packetRays(0), g.segs.data(), g.segs.size(), counters, hooks);
      for (std::uint32_t j = 0; j < g.count; ++j) {
        st.perObject[g.active[j]] += counters[j].samples;
        st.multiSamples += counters[j].samples;
        st.shaded += counters[j].shaded;
        st.leafSkipped += counters[j].leafSkipped;
        st.earlyTerminations += counters[j].earlyTerminations;
        st.recordSamples += counters[j].recordSamples;
      }
      ++st.packetMultiGroups;
    }
  }

  void run() {
    const bool skip = f.options.skipEmpty;
    thread_local std::vector<std::uint8_t> taken;
    thread_local std::vector<MultiGroup> groups;
    runPacket(taken, groups);
    for (std::size_t mi = 0; mi < s.multi.size(); ++mi) {
      if (taken[mi]) continue;
      const std::uint32_t si = s.multi[mi];
      const RaySegment& seg = s.segs[si];
      const std::uint32_t pixel = s.segPixel[si];
      const std::uint16_t* active = s.pool.data() + seg.activeBegin;
      for (std::int64_t k = seg.kBegin; k <= seg.kEnd; ++k) {
        bool any = false;
        for (std::uint32_t i = 0; i < seg.activeCount; ++i) {
          const std::size_t a = active[i];
          const FrameObject& o = f.objects[a];
          if (o.mip) {
            compositeOver(s.acc[pixel], s.mipHits[pixel * nObj + a].contribution);
            ++st.shaded;
            any = true;
            continue;
          }
          const ObjectRay& r = objRay(pixel, a);
          const glm::vec3 p = samplePosition(r, k, f.stepMm);
          if (skip && !o.vis->leafVisible(cellOf(p, o.prep.dims))) {
            ++st.leafSkipped;
            continue;
          }
          ++st.multiSamples;
          float steps = 1.0f;
          const bool boundary = f.exactBoundaries && BoundarySteps::boundary(r, k);
          if (boundary) steps = s.steps[pixel * nObj + a].at(r, k);
          any |= std::visit(
              [&](const auto& acc) {
                if constexpr (std::is_same_v<std::decay_t<decltype(acc)>, std::monostate>)
                  return false;
                else
                  return sample(a, acc, pixel, p, k, boundary ? &steps : nullptr);
              },
              o.acc);
        }
        if (any && terminated(pixel)) break;
      }
    }
  }
};

// -- the stages of a frame -----------------------------------------------------------------------

// The key of a brick's visibility order (FrameObject::key) for this camera.
void orderBricks(FrameObject& o, const PreparedObject& p, const Camera& camera, const RayGenerator& rayGen) {
  o.perspective = camera.projection == Camera::Projection::Perspective;
  if (o.perspective) {
    const glm::vec3 eye(transformPoint(p.voxelFromWorld, camera.position));
    const glm::dvec3 e = glm::clamp(glm::floor(glm::dvec3(eye)), glm::dvec3(-1e12), glm::dvec3(1e12));
    o.eyeBrick = glm::i64vec3(e) >> std::int64_t(o.brickShift);
  } else {
    const glm::vec3 d(transformVector(p.voxelFromWorld, rayGen.forward()));
    for (int ax = 0; ax < 3; ++ax) o.sign[ax] = d[ax] > 0.0f ? 1 : (d[ax] < 0.0f ? -1 : 0);
  }
}

// The packet kernel for an object's brick-wise mono segments, when the options and the object
// allow it.
void preparePacket(FrameObject& fo, const DataSource& src, const SegmentedOptions& options,
                   const FrameLights& lights) {
  if (!options.simd || !fo.bricked || options.traversal != SegmentedOptions::Traversal::BrickWise ||
      !detail::packetKernelAvailable())
    return;
  fo.packet = detail::packetObject(fo.prep, *fo.bricked, *fo.vis, options.skipEmpty, lights,
                                   detail::packetLanes(options.simdLanes), fo.packetObject);
  if (!fo.packet) return;
  fo.packetPlain = fo.packetObject;
  // Records only for objects the packet kernels take; their bricks are filled as segments enter.
  // A pre-integrated sample's front and back values may lie in a brick on the low side, whose
  // records recordsReady() does not fill: those objects gather voxels.
  if (options.gradientRecords && GradientRecords::supports(src.volume().type()) && !fo.prep.preIntegrated) {
    fo.records = &GradientRecords::of(src, options.brickSize);
    if (fo.records->available())
      detail::useRecords(fo.packetObject, *fo.records);
    else
      fo.records = nullptr;
  }
}

// FrameObject::recordsComplete for this frame (after eviction, which may take records away).
void checkRecords(FrameObject& fo, std::uint32_t frame) {
  if (!fo.records) return;
  const glm::ivec3 nb = fo.bricks;
  for (int z = 0; z < nb.z; ++z)
    for (int y = 0; y < nb.y; ++y)
      for (int x = 0; x < nb.x; ++x) {
        if (!fo.vis->brickVisible(x, y, z)) continue;
        for (int dz = 0; dz < 2 && z + dz < nb.z; ++dz)
          for (int dy = 0; dy < 2 && y + dy < nb.y; ++dy)
            for (int dx = 0; dx < 2 && x + dx < nb.x; ++dx) {
              const std::int64_t b = fo.brickIndex(glm::ivec3(x + dx, y + dy, z + dz));
              if (!fo.records->brickUsable(b)) return;
              fo.records->ensure(b, frame);  // stamps it as used
            }
      }
  fo.recordsComplete = true;
}

// The bricks of one bricked volume that a frame's objects need: every brick a visible octree
// node of one of them lies in, and its 26 neighbours (trilinear values and central differences of
// a cell at a brick's border read voxels of the next brick); all bricks without empty-space
// skipping.
struct BrickNeeds {
  const BrickedVolume* bricked = nullptr;
  std::vector<std::uint8_t> needed;
  std::vector<std::size_t> objects;  // indices into Frame::objects
};

void markNeeded(BrickNeeds& n, const ObjectVisibility& vis, bool skipEmpty) {
  const glm::ivec3 nb = n.bricked->bricks();
  if (!skipEmpty) {
    std::fill(n.needed.begin(), n.needed.end(), std::uint8_t(1));
    return;
  }
  for (int z = 0; z < nb.z; ++z)
    for (int y = 0; y < nb.y; ++y)
      for (int x = 0; x < nb.x; ++x) {
        if (!vis.brickVisible(x, y, z)) continue;
        for (int dz = std::max(z - 1, 0); dz <= std::min(z + 1, nb.z - 1); ++dz)
          for (int dy = std::max(y - 1, 0); dy <= std::min(y + 1, nb.y - 1); ++dy)
            for (int dx = std::max(x - 1, 0); dx <= std::min(x + 1, nb.x - 1); ++dx)
              n.needed[std::size_t(n.bricked->brickIndex(dx, dy, dz))] = 1;
      }
}

// Fills the bricks the frame's objects need, in parallel. Room is made first: least-recently-used
// bricks no object of this frame needs are evicted until the missing ones fit the budget. Objects
// of a bricked volume whose missing bricks still do not fit sample the linear voxels instead.
void prepareBricks(Frame& f, const Scene& scene) {
  const auto t0 = Clock::now();
  std::vector<BrickNeeds> needs;
  for (std::size_t i = 0; i < f.objects.size(); ++i) {
    FrameObject& o = f.objects[i];
    if (!o.bricked) continue;
    auto it = std::find_if(needs.begin(), needs.end(), [&](const BrickNeeds& n) { return n.bricked == o.bricked; });
    if (it == needs.end()) {
      it = needs.insert(needs.end(), BrickNeeds{o.bricked, {}, {}});
      it->needed.assign(std::size_t(o.bricked->brickCount()), 0);
    }
    markNeeded(*it, *o.vis, f.options.skipEmpty && !o.mip);  // a MIP scan reads every brick on its rays
    it->objects.push_back(i);
  }
  // One copy of the voxels: when the needed bricks would copy more than half of a source's voxels
  // (so that keeping both exceeds 1.5 times the voxels) and the source allows it, the bricks take
  // all of the voxels and the source's own copy leaves memory (BrickedVolume::holdAllVoxels).
  for (BrickNeeds& n : needs) {
    const DataSource& src = *f.objects[n.objects.front()].prep.object->source;
    if (!src.singleCopy() || n.bricked->holdsAllVoxels()) continue;
    const std::int64_t count = std::count(n.needed.begin(), n.needed.end(), std::uint8_t(1));
    if (2 * std::size_t(count) * n.bricked->slots().brickBytes() <= src.volume().byteSize()) continue;
    std::uint64_t filled = 0;
    n.bricked->holdAllVoxels(f.frame, f.budget, &filled);
    f.bricksFilled += filled;
  }
  std::size_t missingBytes = 0;
  std::vector<std::vector<std::int64_t>> missing(needs.size());
  for (std::size_t n = 0; n < needs.size(); ++n) {
    if (needs[n].bricked->holdsAllVoxels()) ++f.singleCopySources;
    const BrickSlots& slots = needs[n].bricked->slots();
    for (std::int64_t b = 0; b < std::int64_t(needs[n].needed.size()); ++b) {
      if (!needs[n].needed[std::size_t(b)]) continue;
      ++f.bricksNeeded;
      if (slots.ready(b))
        needs[n].bricked->ensure(b, f.frame);  // stamps it: not evicted below
      else
        missing[n].push_back(b);
    }
    missingBytes += missing[n].size() * slots.brickBytes();
    if (!missing[n].empty()) detail::adviseHugePages(slots, &needs[n].needed);
  }
  const std::size_t resident = brickMemory().residentBytes;
  if (resident + missingBytes > f.budget)
    f.bricksEvicted += evictLeastRecent(f.budget > missingBytes ? f.budget - missingBytes : 0, f.frame);
  for (std::size_t n = 0; n < needs.size(); ++n) {
    std::atomic<std::uint64_t> filled{0};
    std::atomic<bool> fits{true};
    const BrickedVolume& bv = *needs[n].bricked;
    parallelFor(
        0, std::int64_t(missing[n].size()),
        [&](std::int64_t i) {
          if (!fits.load(std::memory_order_relaxed)) return;
          bool now = false;
          if (!bv.ensure(missing[n][std::size_t(i)], f.frame, f.budget, &now)) fits.store(false);
          if (now) filled.fetch_add(1, std::memory_order_relaxed);
        },
        scene.render.threads, 8);
    f.bricksFilled += filled.load();
    if (fits) continue;
    for (const std::size_t i : needs[n].objects) {
      FrameObject& o = f.objects[i];
      o.bricked = nullptr;
      o.acc = makeAccessor(*o.prep.object->source, nullptr);
      ++f.linearObjects;
    }
  }
  f.bricksMs = msSince(t0);
}

// Preparation: every object that can contribute, with its visibility (cached across frames), its
// accessor, its brick order, the bricks it needs and, where it qualifies, its packet kernel.
Frame prepareFrame(const Scene& scene, const RayGenerator& rayGen, const SegmentedOptions& options,
                   VisibilityCache& cache, bool record, std::uint32_t frame) {
  const RenderSettings& rs = scene.render;
  Frame f;
  static_cast<detail::FrameSettings&>(f) = detail::FrameSettings::of(scene);
  f.options = options;
  f.record = record;
  f.frame = frame;
  f.budget = options.memoryBudgetBytes > 0 ? options.memoryBudgetBytes : defaultMemoryBudget();
  if (!options.recordsFromFirstUse && options.recordBricksPerFrame > 0)
    f.recordQuota = std::make_unique<std::atomic<std::int64_t>>(options.recordBricksPerFrame);
  std::vector<PreparedObject> prepared = prepareObjects(scene);
  std::vector<std::optional<FrameObject>> built(prepared.size());
  std::vector<double> octreeMs(prepared.size(), 0.0), visibilityMs(prepared.size(), 0.0);
  const auto prepareOne = [&](std::int64_t i) {
    PreparedObject& p = prepared[std::size_t(i)];
    if (p.fullyTransparent) return;  // contributes nothing: no interval, no sample
    FrameObject o;
    const DataSource& src = *p.object->source;
    auto t = Clock::now();
    const MinMaxOctree& tree = MinMaxOctree::of(src, options.brickSize, options.leafSize);
    octreeMs[std::size_t(i)] = msSince(t);
    t = Clock::now();
    o.vis = cache.get(p, tree, rs.stepMm, rs.opacityUnitMm);
    visibilityMs[std::size_t(i)] = msSince(t);
    if (options.skipEmpty && o.vis->visibleLeaves == 0) return;
    // Bricks hold a sample's reads when they lie in its brick's neighbours (markNeeded()): the
    // gradient reaches two voxels, pre-integration's front and back values half a step.
    const bool fitsBricks = !p.preIntegrated || p.preIntegrationReach + 2.0f <= float(options.brickSize);
    if (options.layout == SegmentedOptions::Layout::Bricked && fitsBricks)
      o.bricked = &BrickedVolume::of(src, options.brickSize);
    o.acc = makeAccessor(src, o.bricked);
    o.brickShift = tree.bricks().shift;
    o.bricks = tree.bricks().nodes;
    orderBricks(o, p, scene.camera, rayGen);
    o.mip = p.object->compositing == Compositing::Mip;
    if (o.mip) o.mipPrep = detail::mipPrepared(p, rs.opacityUnitMm);
    o.prep = std::move(p);
    built[std::size_t(i)] = std::move(o);
  };
  // Objects of different sources build their octrees and visibility at once, one object per
  // thread (each build's own parallel loops then run on its thread): many small builds waste
  // less than each one spread over every thread in turn, as in a fan of time points. Objects
  // sharing a source take turns, so that each octree and classification is built once.
  bool distinct = prepared.size() > 1;
  for (std::size_t a = 0; a < prepared.size() && distinct; ++a)
    for (std::size_t b = 0; b < a && distinct; ++b)
      distinct = prepared[a].object->source != prepared[b].object->source;
  if (distinct)
    parallelFor(0, std::int64_t(prepared.size()), prepareOne, rs.threads);
  else
    for (std::size_t i = 0; i < prepared.size(); ++i) prepareOne(std::int64_t(i));
  for (std::optional<FrameObject>& o : built)
    if (o) f.objects.push_back(std::move(*o));
  for (std::size_t i = 0; i < prepared.size(); ++i) {
    f.octreesMs += octreeMs[i];
    f.visibilityMs += visibilityMs[i];
  }
  if (f.objects.size() > 65535) throw ArgumentError("too many objects for one frame");
  prepareBricks(f, scene);
  const auto t = Clock::now();
  for (FrameObject& o : f.objects) {
    if (o.mip) continue;
    preparePacket(o, *o.prep.object->source, options, f.lights);
    if (options.skipEmpty) checkRecords(o, f.frame);
  }
  f.packetMs = msSince(t);
  return f;
}

struct TileRect {
  int x0 = 0, y0 = 0, x1 = 0, y1 = 0;
  std::size_t pixels() const { return std::size_t(x1 - x0) * std::size_t(y1 - y0); }
};

// Segmentation: every ray of the tile intersected with every object, shrunk to the object's
// visible interval and cut into mono and multi segments (segmentation.h).
struct SegmentationStage : TileContext {
  void reset(std::size_t pixels) {
    s.objRays.resize(pixels * nObj);
    if (f.exactBoundaries) s.steps.resize(pixels * nObj);
    s.mipHits.resize(pixels * nObj);
    s.kf.resize(nObj);
    s.kl.resize(nObj);
    s.segs.clear();
    s.pool.clear();
    s.segBegin.resize(pixels);
    s.segCount.resize(pixels);
    s.acc.assign(pixels, glm::vec4(0.0f));
    s.done.assign(pixels, 0);
    s.toViewer.resize(pixels);
    s.pixelXY.resize(pixels);
    s.segPixel.clear();
  }

  void segmentRayOf(std::uint32_t pixel, const Ray& ray) {
    s.singles.clear();
    for (std::size_t a = 0; a < nObj; ++a) {
      const ObjectRay r = f.exactBoundaries
                              ? intersect(f.objects[a].prep, ray, f.stepMm, s.steps[pixel * nObj + a])
                              : intersect(f.objects[a].prep, ray, f.stepMm);
      s.objRays[pixel * nObj + a] = r;
      s.kf[a] = 1;
      s.kl[a] = 0;
      if (r.empty()) continue;
      const FrameObject& o = f.objects[a];
      if (o.mip) {
        detail::MipHit& h = s.mipHits[pixel * nObj + a];
        h = std::visit(
            [&](const auto& acc) {
              if constexpr (std::is_same_v<std::decay_t<decltype(acc)>, std::monostate>)
                return detail::MipHit{};
              else
                return detail::mipScan(o.mipPrep, acc, r, f.stepMm, -glm::vec3(ray.direction), f.lights);
            },
            o.acc);
        st.perObject[a] += h.samples;
        st.mipSamples += h.samples;
        if (h.visible) s.kf[a] = s.kl[a] = h.k;
        continue;
      }
      if (f.options.skipEmpty) {
        visibleInterval(r, f.stepMm, *f.objects[a].vis, s.kf[a], s.kl[a], &st.nodesSkipped);
      } else {
        s.kf[a] = r.kFirst;
        s.kl[a] = r.kLast;
      }
      // Exact boundaries: the interval's end samples, when visible, get segments of their own,
      // which the multi renderer's scalar loop takes (the packet kernels know one step length).
      if (f.exactBoundaries && s.kf[a] <= s.kl[a]) {
        if (s.kf[a] == r.kFirst) s.singles.push_back(r.kFirst);
        if (s.kl[a] == r.kLast) s.singles.push_back(r.kLast);
      }
    }
    s.segBegin[pixel] = std::uint32_t(s.segs.size());
    segmentRay(s.kf, s.kl, s.segs, s.pool, &s.singles);
    s.segCount[pixel] = std::uint32_t(s.segs.size()) - s.segBegin[pixel];
    for (std::uint32_t i = 0; i < s.segCount[pixel]; ++i) s.segPixel.push_back(pixel);
  }

  // Returns the most segments of any ray (the number of waves).
  std::uint32_t run(const RayGenerator& rayGen, const TileRect& t) {
    reset(t.pixels());
    std::uint32_t maxSegs = 0;
    for (int y = t.y0; y < t.y1; ++y)
      for (int x = t.x0; x < t.x1; ++x) {
        const std::uint32_t pixel = std::uint32_t((y - t.y0) * (t.x1 - t.x0) + (x - t.x0));
        const Ray ray = rayGen.ray(x, y);
        s.toViewer[pixel] = -glm::vec3(ray.direction);
        s.pixelXY[pixel] = {x, y};
        segmentRayOf(pixel, ray);
        maxSegs = std::max(maxSegs, s.segCount[pixel]);
      }
    for (const RaySegment& g : s.segs) {
      const std::uint64_t len = std::uint64_t(g.kEnd - g.kBegin + 1);
      if (g.mono()) {
        ++st.monoSegments;
        st.monoLength += len;
      } else {
        ++st.multiSegments;
        st.multiLength += len;
      }
    }
    return maxSegs;
  }
};

// Waves: the w-th segment of every live ray, the mono renderers, then the multi renderer. Each
// segment starts from its ray's accumulated colour, so rays terminate at the reference's sample.
void marchWaves(const TileContext& t, std::uint32_t waves, std::size_t pixels) {
  TileScratch& s = t.s;
  if (s.mono.size() < t.nObj) s.mono.resize(t.nObj);
  t.st.waves = waves;
  MonoStage mono{t};
  MultiStage multi{t};
  for (std::uint32_t w = 0; w < waves; ++w) {
    for (auto& m : s.mono) m.clear();
    s.multi.clear();
    for (std::uint32_t pixel = 0; pixel < pixels; ++pixel) {
      if (s.done[pixel] || w >= s.segCount[pixel]) continue;
      const std::uint32_t si = s.segBegin[pixel] + w;
      const RaySegment& g = s.segs[si];
      if (g.mono())
        s.mono[std::size_t(g.object)].push_back({pixel, g.kBegin, g.kEnd});
      else
        s.multi.push_back(si);
    }
    double tp = threadCpuMs();
    for (std::size_t a = 0; a < t.nObj; ++a) mono.run(a);
    t.st.monoMs += threadCpuMs() - tp;
    tp = threadCpuMs();
    multi.run();
    t.st.multiMs += threadCpuMs() - tp;
  }
}

// One tile from rays to pixels: segmentation, waves of mono and multi segments, compositing.
void renderTile(const Frame& f, const RayGenerator& rayGen, const TileRect& rect, Image& img, TileStats& st) {
  thread_local TileScratch s;
  const std::size_t nObj = f.objects.size();
  st.perObject.assign(nObj, 0);
  const TileContext t{f, s, st, nObj};
  double tp = threadCpuMs();
  const std::uint32_t waves = SegmentationStage{t}.run(rayGen, rect);
  st.segmentationMs += threadCpuMs() - tp;
  marchWaves(t, waves, rect.pixels());
  // Final compositing: the segments composited over each other in depth order (the over
  // operator is associative), so a ray's accumulated colour is its pixel.
  tp = threadCpuMs();
  for (std::uint32_t pixel = 0; pixel < rect.pixels(); ++pixel)
    img.at(s.pixelXY[pixel].x, s.pixelXY[pixel].y) = s.acc[pixel];
  st.compositingMs += threadCpuMs() - tp;
}

}  // namespace

SegmentedRenderer::SegmentedRenderer(SegmentedOptions options) : options_(options) {}

int SegmentedRenderer::packetLanesAvailable() { return detail::packetLanesAvailable(); }

std::string SegmentedRenderer::packetKernelName() {
  return detail::packetKernelAvailable() ? detail::packetTargetName() + "-packet" : "scalar";
}

std::string SegmentedRenderer::packetTargets() { return detail::packetTargets(); }

bool SegmentedRenderer::packetKernelAvailable() {
  return detail::packetKernelAvailable();
}

Image SegmentedRenderer::render(const Scene& scene, RenderStats* stats) {
  const auto t0 = Clock::now();
  const RenderSettings& rs = scene.render;
  validate(scene);
  if (options_.tileSize < 1) throw ArgumentError("tile size must be positive");
  throwIfCancelled();
  const RayGenerator rayGen(scene.camera, rs.width, rs.height);
  const std::uint64_t buildsBefore = cache_.buildCount();
  const FrameLease lease;  // held until the frame's last ray: no brick it reads is evicted meanwhile
  const Frame f = prepareFrame(scene, rayGen, options_, cache_, recorder_ != nullptr, lease.frame());
  const double prepareMs = msSince(t0);

  Image img(rs.width, rs.height);
  const int ts = options_.tileSize;
  const int tilesX = (rs.width + ts - 1) / ts, tilesY = (rs.height + ts - 1) / ts;
  const std::int64_t tiles = std::int64_t(tilesX) * tilesY;
  std::vector<TileStats> tileStats(static_cast<std::size_t>(tiles));
  const auto t1 = Clock::now();
  parallelFor(
      0, tiles,
      [&](std::int64_t t) {
        throwIfCancelled();
        TileRect r;
        r.x0 = int(t % tilesX) * ts;
        r.y0 = int(t / tilesX) * ts;
        r.x1 = std::min(r.x0 + ts, rs.width);
        r.y1 = std::min(r.y0 + ts, rs.height);
        renderTile(f, rayGen, r, img, tileStats[std::size_t(t)]);
      },
      rs.threads, 1);
  const double marchMs = msSince(t1);

  if (recorder_)
    for (TileStats& st : tileStats) recorder_->insert(recorder_->end(), st.records.begin(), st.records.end());
  if (!stats) return img;

  const int threads = rs.threads > 0 ? rs.threads : defaultThreadCount();
  *stats = RenderStats{};
  stats->samplesPerObject.assign(scene.objects.size(), 0);
  TileStats sum;
  for (const TileStats& st : tileStats) {
    sum.add(st);
    for (std::size_t a = 0; a < st.perObject.size(); ++a)
      stats->samplesPerObject[std::size_t(f.objects[a].prep.index)] += st.perObject[a];
  }
  int packetLanes = 0;  // lanes of the packet kernels this frame ran (0: scalar only)
  for (const FrameObject& fo : f.objects)
    if (fo.packet) packetLanes = std::max(packetLanes, fo.packetObject.lanes);
  stats->rays = std::uint64_t(rs.width) * std::uint64_t(rs.height);
  stats->monoSamples = sum.monoSamples;
  stats->multiSamples = sum.multiSamples;
  stats->samples = sum.monoSamples + sum.multiSamples + sum.mipSamples;
  stats->earlyTerminations = sum.earlyTerminations;
  const double th = double(std::max<std::int64_t>(1, std::min<std::int64_t>(threads, tiles)));
  stats->phaseMs = {{"prepare", prepareMs},
                    {"prepare_octrees", f.octreesMs},
                    {"prepare_visibility", f.visibilityMs},
                    {"prepare_bricks", f.bricksMs},
                    {"prepare_packets", f.packetMs},
                    {"segmentation", sum.segmentationMs / th},
                    {"mono", sum.monoMs / th},
                    {"multi", sum.multiMs / th},
                    {"compositing", sum.compositingMs / th},
                    {"march", marchMs}};
  stats->counters = sum.named();
  stats->counters.insert(stats->counters.end(),
                         {{"packet_lanes", double(packetLanes)},
                          {"visibility_builds", double(cache_.buildCount() - buildsBefore)},
                          {"bricks_needed", double(f.bricksNeeded)},
                          {"bricks_filled", double(f.bricksFilled)},
                          {"bricks_evicted", double(f.bricksEvicted)},
                          {"linear_objects", double(f.linearObjects)},
                          {"single_copy_sources", double(f.singleCopySources)},
                          {"derived_bytes", double(brickMemory().residentBytes)},
                          {"derived_peak_bytes", double(brickMemory().peakBytes)},
                          {"memory_budget_bytes", double(f.budget)},
                          {"peak_rss_bytes", double(peakResidentBytes())},
                          {"waves", double(sum.waves)},
                          {"tiles", double(tiles)},
                          {"threads", double(threads)},
                          {"brick_size", double(options_.brickSize)},
                          {"leaf_size", double(options_.leafSize)}});
  stats->totalMs = msSince(t0);
  return img;
}

}  // namespace vobj::render
