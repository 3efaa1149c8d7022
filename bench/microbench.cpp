// vobj-microbench: cost of one reconstruction, one classified and shaded sample, and one transfer
// table lookup, for the linear and the bricked layout. Positions are a fixed pseudo-random walk
// through the volume's interior, the same for every layout, so ratios compare layouts only.
//   build/release/bin/vobj-microbench --benchmark_min_time=0.2
#include <benchmark/benchmark.h>

#include <cstdint>
#include <random>
#include <vector>

#if defined(__x86_64__)
#include <immintrin.h>
#endif

#include "vobj/render/bricked_volume.h"
#include "vobj/render/kernels.h"
#include "vobj/render/synthetic.h"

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

#if defined(__x86_64__)
// Hardware gather vs eight scalar loads and inserts (the packet kernel's choice, mono_packet.cpp):
// 8 independent 8-lane gathers of 32-bit values from an L1-resident table per iteration.
constexpr int kGatherTable = 4096;
alignas(64) std::int32_t gatherTable[kGatherTable];

__attribute__((target("avx2"))) void gatherIndices(__m256i* idx) {
  for (int j = 0; j < 8; ++j)
    idx[j] = _mm256_setr_epi32(j, 17 * j + 3, 300 + j, 901 - j, 2000 + 5 * j, 33 + j, 4000 - j, 77 + 9 * j);
}

__attribute__((target("avx2"))) void gatherHw(benchmark::State& state) {
  __m256i idx[8];
  gatherIndices(idx);
  __m256i acc = _mm256_setzero_si256();
  for (auto _ : state) {
    for (int j = 0; j < 8; ++j) {
      benchmark::DoNotOptimize(idx[j]);
      acc = _mm256_add_epi32(acc, _mm256_i32gather_epi32(gatherTable, idx[j], 4));
    }
  }
  benchmark::DoNotOptimize(acc);
  state.SetItemsProcessed(state.iterations() * 8);
}
__attribute__((target("avx2"))) void gatherEmulated(benchmark::State& state) {
  __m256i idx[8];
  gatherIndices(idx);
  __m256i acc = _mm256_setzero_si256();
  for (auto _ : state) {
    for (int j = 0; j < 8; ++j) {
      benchmark::DoNotOptimize(idx[j]);
      const __m128i lo = _mm256_castsi256_si128(idx[j]), hi = _mm256_extracti128_si256(idx[j], 1);
      const long long q0 = _mm_cvtsi128_si64(lo), q1 = _mm_extract_epi64(lo, 1);
      const long long q2 = _mm_cvtsi128_si64(hi), q3 = _mm_extract_epi64(hi, 1);
      const auto at = [](long long q, int s) { return gatherTable[std::int32_t(q >> s)]; };
      __m128i r0 = _mm_cvtsi32_si128(at(q0, 0));
      r0 = _mm_insert_epi32(r0, at(q0, 32), 1);
      r0 = _mm_insert_epi32(r0, at(q1, 0), 2);
      r0 = _mm_insert_epi32(r0, at(q1, 32), 3);
      __m128i r1 = _mm_cvtsi32_si128(at(q2, 0));
      r1 = _mm_insert_epi32(r1, at(q2, 32), 1);
      r1 = _mm_insert_epi32(r1, at(q3, 0), 2);
      r1 = _mm_insert_epi32(r1, at(q3, 32), 3);
      acc = _mm256_add_epi32(acc, _mm256_set_m128i(r1, r0));
    }
  }
  benchmark::DoNotOptimize(acc);
  state.SetItemsProcessed(state.iterations() * 8);
}
void BM_Gather8Hardware(benchmark::State& state) {
  if (!__builtin_cpu_supports("avx2")) return state.SkipWithError("no AVX2");
  gatherHw(state);
}
void BM_Gather8Emulated(benchmark::State& state) {
  if (!__builtin_cpu_supports("avx2")) return state.SkipWithError("no AVX2");
  gatherEmulated(state);
}
BENCHMARK(BM_Gather8Hardware);
BENCHMARK(BM_Gather8Emulated);
#endif

BENCHMARK(BM_TrilinearLinear);
BENCHMARK(BM_TrilinearBricked);
BENCHMARK(BM_SampleShadedLinear);
BENCHMARK(BM_SampleShadedBricked);
BENCHMARK(BM_TransferLookup);
BENCHMARK(BM_BuildBricks)->Arg(8)->Arg(16)->Arg(32)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
