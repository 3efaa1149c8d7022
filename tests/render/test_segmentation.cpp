// The segmentation's walk (segmentation.h): visibleInterval() must give exactly the first and the
// last sample of a ray whose leaf is visible, as a scan of every sample finds them, whatever the
// jumps over invisible nodes it takes to get there.
#include <gtest/gtest.h>

#include <random>

#include "vobj/render/accel/brick_octree.h"
#include "vobj/render/accel/segmentation.h"
#include "vobj/render/accel/visibility.h"
#include "vobj/render/kernels/prepared_object.h"
#include "vobj/render/phantoms/synthetic.h"

using namespace vobj;
using namespace vobj::render;

namespace {

// Every sample of [r.kFirst, r.kLast] tested: first and last with a visible leaf.
bool scan(const ObjectRay& r, double step, const ObjectVisibility& vis, std::int64_t& first, std::int64_t& last) {
  first = 1;
  last = 0;
  bool found = false;
  for (std::int64_t k = r.kFirst; k <= r.kLast; ++k)
    if (vis.leafVisible(cellOf(samplePosition(r, k, step), vis.dims))) {
      if (!found) first = k;
      last = k;
      found = true;
    }
  return found;
}

dvec3 randomUnit(std::mt19937& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  dvec3 d(n(rng), n(rng), n(rng));
  // Some rays exactly along an axis or in an axis plane: zero direction components.
  const int kind = std::uniform_int_distribution<int>(0, 5)(rng);
  if (kind == 0) d = dvec3(0.0, 0.0, 0.0), d[std::uniform_int_distribution<int>(0, 2)(rng)] = n(rng) < 0 ? -1.0 : 1.0;
  if (kind == 1) d[std::uniform_int_distribution<int>(0, 2)(rng)] = 0.0;
  return glm::normalize(d);
}

struct Case {
  const char* name;
  Scene scene;
  int brick, leaf;
};

}  // namespace

TEST(Segmentation, VisibleIntervalIsTheFirstAndLastVisibleSample) {
  std::vector<Case> cases;
  // Many bricks per axis, so that jumps cross nodes of every size; a clip plane cuts some away.
  cases.push_back({"torso", synth::torsoScene({96, 80, 72}, {2.0, 2.5, 3.0}, 32, 32), 8, 2});
  cases.push_back({"torso, clipped, bricks 16", synth::torsoScene({120, 64, 50}, {1.5, 1.5, 4.0}, 32, 32), 16, 4});
  cases.back().scene.objects[0].clipPlanes.push_back({glm::normalize(dvec3(1.0, 0.4, -0.3)), 10.0});
  cases.push_back({"torso, bone only", synth::torsoScene({64, 64, 64}, {3.0, 3.0, 3.0}, 32, 32), 8, 4});
  cases.back().scene.objects[0].transfer = synth::rampTransfer(400.0f, 1200.0f, glm::vec3(1.0f), 0.5f);
  // One slice (a 2D image as a volume): no face in z bounds anything.
  cases.push_back({"torso, one slice", synth::torsoScene({80, 70, 1}, {2.0, 2.0, 2.0}, 32, 32), 8, 2});
  std::mt19937 rng(17);
  for (Case& c : cases) {
    SCOPED_TRACE(c.name);
    const auto prepared = prepareObjects(c.scene);
    const PreparedObject& o = prepared[0];
    const MinMaxOctree tree(*o.volume, o.labels, c.brick, c.leaf);
    const ObjectVisibility vis = computeVisibility(o, tree);
    ASSERT_GT(vis.visibleLeaves, 0u);
    ASSERT_LT(vis.visibleLeaves, tree.leaves().count());
    // World-space bounding sphere of the object (a corner-to-corner radius around its centre).
    const dmat4 worldFromVoxel = glm::inverse(o.voxelFromWorld);
    const dvec3 centre = dvec3(worldFromVoxel * dvec4(dvec3(o.dims) * 0.5, 1.0));
    const double radius = glm::length(dvec3(worldFromVoxel * dvec4(dvec3(o.dims), 1.0)) - dvec3(worldFromVoxel * dvec4(0, 0, 0, 1)));
    int hits = 0, misses = 0;
    for (int i = 0; i < 4000; ++i) {
      // Mostly steps around a voxel; one ray in ten samples 20-50 times per voxel.
      const double step = i % 10 == 0 ? std::uniform_real_distribution<double>(0.05, 0.1)(rng)
                                      : std::uniform_real_distribution<double>(0.2, 3.0)(rng);
      Ray ray;
      ray.direction = randomUnit(rng);
      // Origin behind the object, aimed through a random point near it; one ray in eight starts
      // 100 m away (large coordinates: the walk's rounding margin grows with them).
      const dvec3 aim = centre + randomUnit(rng) * std::uniform_real_distribution<double>(0.0, 0.6 * radius)(rng);
      const double back = i % 8 == 3 ? 1e5 : radius * std::uniform_real_distribution<double>(1.0, 1.5)(rng);
      ray.origin = aim - ray.direction * back;
      const ObjectRay r = intersect(o, ray, step);
      if (r.empty()) continue;
      std::int64_t f0, l0, f1 = -7, l1 = -7;
      const bool want = scan(r, step, vis, f0, l0);
      const bool got = visibleInterval(r, step, vis, f1, l1);
      ASSERT_EQ(got, want) << "ray " << i;
      if (!want) {
        ++misses;
        continue;
      }
      ++hits;
      ASSERT_EQ(f1, f0) << "ray " << i << " step " << step;
      ASSERT_EQ(l1, l0) << "ray " << i << " step " << step;
    }
    // Both kinds of ray occur (the test would prove nothing otherwise).
    EXPECT_GT(hits, 500);
    EXPECT_GT(misses, 100);
  }
}
