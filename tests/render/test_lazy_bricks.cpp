// Derived brick data is prepared only for what a scene shows (brick_slots.h): bricked voxels for
// the bricks a visible octree node lies in (and their neighbours), gradient records for the bricks
// mono segments enter, both reused across frames and refilled after eviction under a memory
// budget, with the same image. Shown by the renderers' counters and the stores' brick states.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "vobj/core/parallel.h"
#include "vobj/render/accel/brick_octree.h"
#include "vobj/render/accel/brick_slots.h"
#include "vobj/render/accel/bricked_volume.h"
#include "vobj/render/accel/gradient_records.h"
#include "vobj/render/accel/visibility.h"
#include "vobj/render/phantoms/synthetic.h"
#include "vobj/render/renderers/reference_renderer.h"
#include "vobj/render/renderers/segmented_renderer.h"
#include "brute_force.h"

using namespace vobj;
using namespace vobj::render;
using vobj::render::test::maxAlpha;
using vobj::render::test::maxDiff;

namespace {

constexpr int kBrick = 16;

double counterOf(const RenderStats& st, const std::string& name) {
  for (const auto& [k, v] : st.counters)
    if (k == name) return v;
  ADD_FAILURE() << "no counter " << name;
  return 0.0;
}

// 64^3 int16 voxels (4^3 bricks of 16): a bright ball (200) in the low corner, a dim one (80) in
// the high corner, air (0) elsewhere; each ball's bricks are a corner block of 2^3.
std::shared_ptr<DataSource> twoBalls(const std::string& id) {
  return synth::makeSource(id, synth::makeVolume({64, 64, 64}, dvec3(1.0), VoxelType::Int16, [](const dvec3& w) {
                             const double a = glm::length(w - dvec3(-16.0)), b = glm::length(w - dvec3(16.0));
                             return a < 10.0 ? 200.0 : (b < 10.0 ? 80.0 : 0.0);
                           }));
}

Scene ballScene(const std::shared_ptr<DataSource>& src, float tfLo) {
  Scene s;
  s.sources = {src};
  VObject o;
  o.id = "balls";
  o.source = src;
  o.transfer = synth::rampTransfer(tfLo, tfLo + 40.0f, glm::vec3(0.9f, 0.8f, 0.6f), 0.4f);
  s.objects = {o};
  s.camera = synth::framingCamera(dvec3(0.0), 56.0, dvec3(0.3, 1.0, 0.2));
  s.render.width = 64;
  s.render.height = 64;
  s.render.stepMm = 0.7;
  return s;
}

SegmentedOptions options() {
  SegmentedOptions o;
  o.brickSize = kBrick;
  return o;
}

ObjectVisibility visibilityOf(const Scene& s) {
  return computeVisibility(prepareObjects(s).front(), MinMaxOctree::of(*s.sources[0], kBrick, 4));
}

}  // namespace

// Voxel bricks: exactly the visible bricks and their neighbours; records: only bricks at or just
// above a visible one (where mono segments sample); the image is the reference's.
TEST(LazyBricks, InvisibleBricksGetNothing) {
  const auto src = twoBalls("balls");
  const Scene s = ballScene(src, 150.0f);  // only the bright ball
  SegmentedOptions o = options();
  o.recordsFromFirstUse = true;
  SegmentedRenderer seg(o);
  RenderStats st;
  const Image img = seg.render(s, &st);
  EXPECT_GT(maxAlpha(img), 0.05f);
  EXPECT_LE(maxDiff(img, ReferenceRenderer().render(s)), 1e-4f);

  const ObjectVisibility vis = visibilityOf(s);
  const BrickedVolume& bv = BrickedVolume::of(*src, kBrick);
  const glm::ivec3 nb = bv.bricks();
  ASSERT_EQ(nb, glm::ivec3(4));
  const auto near = [&](int x, int y, int z, int lo, int hi) {
    for (int dz = lo; dz <= hi; ++dz)
      for (int dy = lo; dy <= hi; ++dy)
        for (int dx = lo; dx <= hi; ++dx) {
          const int cx = x - dx, cy = y - dy, cz = z - dz;
          if (cx >= 0 && cy >= 0 && cz >= 0 && cx < nb.x && cy < nb.y && cz < nb.z && vis.brickVisible(cx, cy, cz))
            return true;
        }
    return false;
  };
  int filled = 0, needed = 0;
  for (int z = 0; z < nb.z; ++z)
    for (int y = 0; y < nb.y; ++y)
      for (int x = 0; x < nb.x; ++x) {
        const bool n = near(x, y, z, -1, 1);
        needed += n ? 1 : 0;
        EXPECT_EQ(bv.brickReady(bv.brickIndex(x, y, z)), n) << x << " " << y << " " << z;
        filled += bv.brickReady(bv.brickIndex(x, y, z)) ? 1 : 0;
      }
  EXPECT_EQ(counterOf(st, "bricks_needed"), double(needed));
  EXPECT_EQ(counterOf(st, "bricks_filled"), double(needed));
  EXPECT_LT(needed, 64) << "every brick needed: the test shows nothing";
  EXPECT_EQ(bv.slots().residentCount(), filled);

  if (!SegmentedRenderer::packetKernelAvailable()) return;
  const GradientRecords* rec = src->find<GradientRecords>(GradientRecords::key(kBrick));
  ASSERT_NE(rec, nullptr);
  int withRecords = 0;
  for (int z = 0; z < nb.z; ++z)
    for (int y = 0; y < nb.y; ++y)
      for (int x = 0; x < nb.x; ++x) {
        const std::int64_t b = bv.brickIndex(x, y, z);
        if (rec->slots()->state(b) == BrickSlots::Empty) continue;
        ++withRecords;
        EXPECT_TRUE(near(x, y, z, 0, 1)) << "records of brick " << x << " " << y << " " << z
                                         << ", which no mono segment samples";
      }
  EXPECT_GT(withRecords, 0);
  EXPECT_EQ(counterOf(st, "record_bricks_filled"), double(withRecords));
  EXPECT_GT(counterOf(st, "packet_record_samples"), 0.0);
}

// By default one image fills no gradient records; the next frame fills them for the bricks its
// mono segments enter again and reads them, for the same image.
TEST(LazyBricks, RecordsFromTheSecondFrame) {
  if (!SegmentedRenderer::packetKernelAvailable()) GTEST_SKIP() << "no packet kernel here (records unused)";
  const auto src = twoBalls("balls");
  const Scene s = ballScene(src, 50.0f);
  // One thread: with several, which rays reach a brick together (and so which samples the packet
  // kernel, the one that reads records, takes) depends on the threads' interleaving.
  vobj::setDefaultThreadCount(1);
  struct Restore {
    ~Restore() { vobj::setDefaultThreadCount(0); }
  } restore;
  SegmentedRenderer seg(options());
  RenderStats a, b;
  const Image first = seg.render(s, &a);
  EXPECT_EQ(counterOf(a, "record_bricks_filled"), 0.0);
  EXPECT_EQ(counterOf(a, "packet_record_samples"), 0.0);
  EXPECT_GT(counterOf(a, "packet_brick_passes"), 0.0);
  const Image second = seg.render(s, &b);
  EXPECT_GT(counterOf(b, "record_bricks_filled"), 0.0);
  EXPECT_GT(counterOf(b, "packet_record_samples"), 0.5 * double(b.monoSamples));
  EXPECT_EQ(maxDiff(first, second), 0.0f) << "gradient records changed the image";
}

// A camera move changes neither visibility nor the needed bricks: nothing is filled; the first
// camera again fills no record either (records filled from a brick's first use, so that the
// first frame filled every record that camera's segments read).
TEST(LazyBricks, CameraMoveFillsNothing) {
  const auto src = twoBalls("balls");
  Scene s = ballScene(src, 50.0f);
  SegmentedOptions o = options();
  o.recordsFromFirstUse = true;
  SegmentedRenderer seg(o);
  RenderStats st;
  const Image first = seg.render(s, &st);
  EXPECT_GT(counterOf(st, "bricks_filled"), 0.0);
  const Camera camera = s.camera;
  s.camera = synth::framingCamera(dvec3(2.0, 0.0, -3.0), 60.0, dvec3(-0.6, 1.0, -0.3));
  const Image moved = seg.render(s, &st);
  EXPECT_GT(maxDiff(first, moved), 0.01f) << "the camera move changed nothing";
  EXPECT_EQ(counterOf(st, "visibility_builds"), 0.0);
  EXPECT_EQ(counterOf(st, "bricks_filled"), 0.0);
  EXPECT_LE(maxDiff(moved, ReferenceRenderer().render(s)), 1e-4f);
  s.camera = camera;
  const Image again = seg.render(s, &st);
  EXPECT_EQ(counterOf(st, "bricks_filled"), 0.0);
  EXPECT_EQ(counterOf(st, "record_bricks_filled"), 0.0);
  EXPECT_EQ(maxDiff(first, again), 0.0f);
}

// A transfer function that reveals the second ball fills exactly the bricks that became needed,
// and no brick is ever filled twice.
TEST(LazyBricks, TransferChangeFillsOnlyWhatBecameVisible) {
  const auto src = twoBalls("balls");
  Scene s = ballScene(src, 150.0f);
  SegmentedRenderer seg(options());
  RenderStats a, b;
  seg.render(s, &a);
  s.objects[0].transfer = synth::rampTransfer(50.0f, 90.0f, glm::vec3(0.9f, 0.8f, 0.6f), 0.4f);
  const Image both = seg.render(s, &b);
  EXPECT_EQ(counterOf(b, "visibility_builds"), 1.0);
  EXPECT_GT(counterOf(b, "bricks_needed"), counterOf(a, "bricks_needed"));
  EXPECT_EQ(counterOf(b, "bricks_filled"), counterOf(b, "bricks_needed") - counterOf(a, "bricks_needed"));
  const BrickedVolume& bv = BrickedVolume::of(*src, kBrick);
  EXPECT_EQ(bv.slots().fillCount(), std::uint64_t(bv.slots().residentCount()));
  if (const GradientRecords* rec = src->find<GradientRecords>(GradientRecords::key(kBrick))) {
    EXPECT_EQ(rec->slots()->fillCount(), std::uint64_t(rec->slots()->residentCount()));
  }
  EXPECT_LE(maxDiff(both, ReferenceRenderer().render(s)), 1e-4f);
}

// Under a budget that holds one source's bricks, rendering another source evicts the first's
// (least recently used), the process stays within the budget, and the first renders the same
// image again after its bricks are refilled.
TEST(LazyBricks, BudgetEvictsLeastRecentlyUsed) {
  const auto one = twoBalls("one"), two = twoBalls("two");
  const Scene s1 = ballScene(one, 50.0f), s2 = ballScene(two, 50.0f);
  SegmentedOptions o = options();
  o.gradientRecords = false;
  RenderStats st;
  const std::size_t base = brickMemory().residentBytes;
  const Image first = SegmentedRenderer(o).render(s1, &st);
  const double needed = counterOf(st, "bricks_needed");
  const std::size_t brickBytes = BrickedVolume::of(*one, kBrick).slots().brickBytes();
  ASSERT_GT(needed, 0.0);
  EXPECT_EQ(brickMemory().residentBytes, base + std::size_t(needed) * brickBytes);

  o.memoryBudgetBytes = base + std::size_t(needed + 2.0) * brickBytes;  // one source's bricks, not two
  SegmentedRenderer seg(o);
  const Image second = seg.render(s2, &st);
  EXPECT_EQ(counterOf(st, "linear_objects"), 0.0);
  EXPECT_GT(counterOf(st, "bricks_evicted"), 0.0);
  EXPECT_EQ(counterOf(st, "bricks_filled"), needed);
  EXPECT_LE(brickMemory().residentBytes, o.memoryBudgetBytes);
  EXPECT_LE(counterOf(st, "derived_bytes"), double(o.memoryBudgetBytes));
  EXPECT_EQ(maxDiff(first, second), 0.0f) << "two sources of the same voxels";

  const std::int64_t kept = BrickedVolume::of(*one, kBrick).slots().residentCount();
  EXPECT_LT(kept, std::int64_t(needed));
  const Image again = seg.render(s1, &st);
  EXPECT_EQ(counterOf(st, "bricks_filled"), needed - double(kept)) << "the evicted bricks are filled again";
  EXPECT_LE(brickMemory().residentBytes, o.memoryBudgetBytes);
  EXPECT_EQ(maxDiff(first, again), 0.0f);
  EXPECT_GT(counterOf(st, "peak_rss_bytes"), 0.0);
}

// Gradient records are optional data: under a budget that holds the needed bricks and three
// bricks of records, a frame fills three, the next fills none (they stop growing at the budget,
// nothing is evicted for them), and the images are the reference's.
TEST(LazyBricks, RecordsStopGrowingAtTheBudget) {
  if (!SegmentedRenderer::packetKernelAvailable()) GTEST_SKIP() << "no packet kernel here (records unused)";
  SegmentedOptions o = options();
  o.recordsFromFirstUse = true;
  o.recordBricksPerFrame = 0;
  RenderStats st;
  const auto probe = twoBalls("probe");
  SegmentedRenderer(o).render(ballScene(probe, 50.0f), &st);
  const double needed = counterOf(st, "bricks_needed");
  ASSERT_GT(counterOf(st, "record_bricks_filled"), 3.0) << "the scene needs more than three bricks of records";

  const auto src = twoBalls("budgeted");
  const Scene s = ballScene(src, 50.0f);
  const std::size_t base = brickMemory().residentBytes;
  const std::size_t brickBytes = BrickedVolume::of(*src, kBrick).slots().brickBytes();
  const std::size_t recordBytes = std::size_t(kBrick) * kBrick * kBrick * 8;
  o.memoryBudgetBytes = base + std::size_t(needed) * brickBytes + 3 * recordBytes;
  SegmentedRenderer seg(o);
  const Image first = seg.render(s, &st);
  EXPECT_EQ(counterOf(st, "bricks_filled"), needed);
  EXPECT_EQ(counterOf(st, "record_bricks_filled"), 3.0);
  EXPECT_LE(counterOf(st, "derived_bytes"), double(o.memoryBudgetBytes));
  const Image second = seg.render(s, &st);
  EXPECT_EQ(counterOf(st, "record_bricks_filled"), 0.0) << "records grew past the budget";
  EXPECT_EQ(counterOf(st, "bricks_evicted"), 0.0);
  EXPECT_LE(counterOf(st, "derived_peak_bytes") - double(base), double(o.memoryBudgetBytes - base));
  const GradientRecords* rec = src->find<GradientRecords>(GradientRecords::key(kBrick));
  ASSERT_NE(rec, nullptr);
  EXPECT_EQ(rec->slots()->residentCount(), 3);
  const Image ref = ReferenceRenderer().render(s);
  EXPECT_LE(maxDiff(first, ref), 1e-4f);
  EXPECT_EQ(maxDiff(first, second), 0.0f);
}

// A 20-phase cardiac series played four phases at a time under a default budget that holds the
// bricks of about eight phases: every frame renders from bricks (no object falls back to the
// linear voxels), least-recently-used phases are evicted for the new ones, the derived data never
// exceeds the budget, and each frame is the reference's image.
TEST(LazyBricks, TwentyPhaseSeriesRendersWithinTheDefaultBudget) {
  std::vector<std::shared_ptr<DataSource>> phases;
  for (int t = 0; t < 20; ++t)
    phases.push_back(synth::makeSource("phase" + std::to_string(t),
                                       synth::makeCardiacPhase(t, 20, {48, 48, 40}, dvec3(1.0))));
  const auto sceneOf = [&](int first) {
    Scene s;
    for (int i = 0; i < 4; ++i) {
      VObject o;
      o.id = phases[std::size_t(first + i)]->id();
      o.source = phases[std::size_t(first + i)];
      o.transfer = synth::rampTransfer(150.0f, 300.0f, glm::vec3(0.9f, 0.3f, 0.3f), 0.4f);
      o.worldFromObject = translation(dvec3((double(i) - 1.5) * 40.0, 0.0, 0.0));
      s.sources.push_back(phases[std::size_t(first + i)]);
      s.objects.push_back(o);
    }
    s.camera = synth::framingCamera(dvec3(0.0), 100.0, dvec3(0.0, 1.0, 0.0));
    s.render.width = 96;
    s.render.height = 48;
    s.render.stepMm = 0.8;
    return s;
  };
  SegmentedOptions o = options();
  o.gradientRecords = false;
  RenderStats st;
  const std::size_t base = brickMemory().residentBytes;
  {
    const auto probe = synth::makeSource("probe", synth::makeCardiacPhase(0, 20, {48, 48, 40}, dvec3(1.0)));
    Scene s = sceneOf(0);
    for (VObject& obj : s.objects) obj.source = probe;
    s.sources = {probe};
    SegmentedRenderer(o).render(s, &st);
  }
  const std::size_t perPhase = std::size_t(counterOf(st, "bricks_needed")) * std::size_t(kBrick * kBrick * kBrick) * 2;
  ASSERT_GT(perPhase, 0u);
  ASSERT_EQ(brickMemory().residentBytes, base) << "the probe's bricks went with it";
  setDefaultMemoryBudget(base + 8 * perPhase);
  struct Restore {
    ~Restore() { setDefaultMemoryBudget(0); }
  } restore;
  SegmentedRenderer seg(o);
  double evicted = 0.0;
  for (int round = 0; round < 2; ++round)
    for (int first = 0; first < 20; first += 4) {
      SCOPED_TRACE(testing::Message() << "phases " << first << "-" << first + 3 << ", round " << round);
      const Scene s = sceneOf(first);
      const Image img = seg.render(s, &st);
      EXPECT_EQ(counterOf(st, "linear_objects"), 0.0);
      EXPECT_EQ(counterOf(st, "memory_budget_bytes"), double(base + 8 * perPhase));
      EXPECT_LE(counterOf(st, "derived_bytes"), double(base + 8 * perPhase));
      EXPECT_GT(maxAlpha(img), 0.05f);
      EXPECT_LE(maxDiff(img, ReferenceRenderer().render(s)), 1e-4f);
      evicted += counterOf(st, "bricks_evicted");
    }
  EXPECT_GT(evicted, 0.0) << "twenty phases fit the budget: the test shows nothing";
}

// One copy of the voxels: a source that allows it (DataSource::singleCopy), shown by a transfer
// function under which its needed bricks exceed half of its voxels, is held in bricks alone: its
// own voxels leave memory (Volume::voxelsMovedOut). The image is the same as with both copies,
// later frames fill gradient records from the bricks without bringing the voxels back, and the
// first read of the voxels brings back exactly the voxels they were. A source showing little (its
// bricks a small part of it) keeps both copies.
TEST(LazyBricks, SingleCopyWhenTheBricksHoldMostOfTheVoxels) {
  const auto plain = twoBalls("plain"), single = twoBalls("single");
  single->setSingleCopy(true);
  const Volume original = single->volume();
  const Scene fog = ballScene(plain, -20.0f);  // the air (0) is visible: every brick is needed
  Scene fogSingle = fog;
  fogSingle.sources = {single};
  fogSingle.objects[0].source = single;
  SegmentedRenderer a(options()), b(options());
  RenderStats sa, sb;
  const Image both = a.render(fog, &sa);
  const Image one = b.render(fogSingle, &sb);
  EXPECT_EQ(counterOf(sa, "single_copy_sources"), 0.0);
  EXPECT_EQ(counterOf(sb, "single_copy_sources"), 1.0);
  EXPECT_FALSE(plain->volume().voxelsMovedOut());
  EXPECT_TRUE(single->volume().voxelsMovedOut());
  EXPECT_TRUE(BrickedVolume::of(*single, kBrick).holdsAllVoxels());
  EXPECT_EQ(counterOf(sb, "bricks_filled"), 64.0);
  EXPECT_EQ(maxDiff(both, one), 0.0f);
  const Image again = b.render(fogSingle, &sb);  // records from the second frame, read from the bricks
  if (SegmentedRenderer::packetKernelAvailable()) {
    EXPECT_GT(counterOf(sb, "record_bricks_filled"), 0.0);
  }
  EXPECT_EQ(counterOf(sb, "bricks_filled"), 0.0);
  EXPECT_TRUE(single->volume().voxelsMovedOut()) << "the records brought the voxels back";
  EXPECT_EQ(maxDiff(both, again), 0.0f);
  EXPECT_EQ(maxDiff(both, b.render(fogSingle)), 0.0f);  // with the records read

  const auto back = single->volume().voxels<std::int16_t>();  // brings them back
  EXPECT_FALSE(single->volume().voxelsMovedOut());
  const auto want = original.voxels<std::int16_t>();
  ASSERT_EQ(back.size(), want.size());
  EXPECT_TRUE(std::equal(back.begin(), back.end(), want.begin()));
  EXPECT_LE(maxDiff(both, ReferenceRenderer().render(fogSingle)), 1e-4f);

  const auto little = twoBalls("little");
  little->setSingleCopy(true);
  Scene bright = ballScene(little, 150.0f);
  SegmentedRenderer(options()).render(bright, &sb);
  EXPECT_EQ(counterOf(sb, "single_copy_sources"), 0.0);
  EXPECT_FALSE(little->volume().voxelsMovedOut());
}
