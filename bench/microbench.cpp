// vobj-microbench: cost of one reconstruction, one classified and shaded sample, and one transfer
// table lookup, for the linear and the bricked layout. Positions are a fixed pseudo-random walk
// through the volume's interior, the same for every layout, so ratios compare layouts only.
//   build/release/bin/vobj-microbench --benchmark_min_time=0.2
#include <benchmark/benchmark.h>

#include <cstdint>
#include <random>
#include <vector>

#include "vobj/render/accel/bricked_volume.h"
#include "vobj/render/kernels/shading.h"
#include "vobj/render/phantoms/synthetic.h"

namespace {
using namespace vobj;
using namespace vobj::render;

struct Fixture {
  Scene scene = synth::torsoScene({128, 96, 112}, {3.0, 3.0, 3.0});
  std::vector<PreparedObject> prepared = prepareObjects(scene);
  FrameLights lights = FrameLights::from(scene);
  std::vector<glm::vec3> walk;  // coherent: short steps along a random direction, restarted often
  Fixture() {
    std::mt19937 rng(7);
    const glm::vec3 n(prepared.front().dims);
    std::uniform_real_distribution<float> u(0.0f, 1.0f);
    glm::vec3 p(n * 0.5f), d(1, 0, 0);
    for (int i = 0; i < 1 << 16; ++i) {
      if (i % 256 == 0) {
        p = glm::vec3(u(rng), u(rng), u(rng)) * (n - 4.0f) + 2.0f;
        d = glm::normalize(glm::vec3(u(rng) - 0.5f, u(rng) - 0.5f, u(rng) - 0.5f)) * 0.5f;
      }
      p = glm::clamp(p + d, glm::vec3(1.0f), n - 2.0f);
      walk.push_back(p);
    }
  }
  const Volume& volume() const { return scene.objects.front().source->volume(); }
};

const Fixture& fixture() {
  static const Fixture f;
  return f;
}

template <class Accessor>
void runTrilinear(benchmark::State& state, const Accessor& a) {
  const auto& walk = fixture().walk;
  std::size_t i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(trilinear(a, walk[i]));
    i = (i + 1) & (walk.size() - 1);
  }
  state.SetItemsProcessed(state.iterations());
}

template <class Accessor>
void runSample(benchmark::State& state, const Accessor& a) {
  const Fixture& f = fixture();
  const glm::vec3 toViewer(0.0f, -1.0f, 0.0f);
  std::size_t i = 0, visible = 0;
  glm::vec4 out(0.0f);
  for (auto _ : state) {
    visible += sampleObject(f.prepared.front(), a, f.walk[i], toViewer, f.lights, out);
    benchmark::DoNotOptimize(out);
    i = (i + 1) & (f.walk.size() - 1);
  }
  state.SetItemsProcessed(state.iterations());
  state.counters["visible_fraction"] = double(visible) / double(state.iterations());
}

void BM_TrilinearLinear(benchmark::State& s) { runTrilinear(s, LinearAccessor<std::int16_t>(fixture().volume())); }
void BM_TrilinearBricked(benchmark::State& s) {
  const BrickedVolume& b = BrickedVolume::of(*fixture().scene.objects.front().source, 16);
  runTrilinear(s, BrickedAccessor<std::int16_t>(b));
}
void BM_SampleShadedLinear(benchmark::State& s) { runSample(s, LinearAccessor<std::int16_t>(fixture().volume())); }
void BM_SampleShadedBricked(benchmark::State& s) {
  const BrickedVolume& b = BrickedVolume::of(*fixture().scene.objects.front().source, 16);
  runSample(s, BrickedAccessor<std::int16_t>(b));
}
void BM_TransferLookup(benchmark::State& state) {
  const TransferTable& t = fixture().prepared.front().regions.front().table;
  float v = -1000.0f;
  for (auto _ : state) {
    benchmark::DoNotOptimize(t.lookup(v));
    v = v > 2000.0f ? -1000.0f : v + 0.37f;
  }
  state.SetItemsProcessed(state.iterations());
}
void BM_BuildBricks(benchmark::State& state) {
  for (auto _ : state) benchmark::DoNotOptimize(BrickedVolume(fixture().volume(), int(state.range(0))));
  state.SetBytesProcessed(state.iterations() * std::int64_t(fixture().volume().byteSize()));
}

BENCHMARK(BM_TrilinearLinear);
BENCHMARK(BM_TrilinearBricked);
BENCHMARK(BM_SampleShadedLinear);
BENCHMARK(BM_SampleShadedBricked);
BENCHMARK(BM_TransferLookup);
BENCHMARK(BM_BuildBricks)->Arg(8)->Arg(16)->Arg(32)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
