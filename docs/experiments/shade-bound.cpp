// Upper bound of the packet kernel's per-sample work (docs/performance.md, "Session 6").
//
// Drives the 32-lane AVX-512 kernel's own ObjectKernel<int16_t>::position(), shade() and
// Lanes::composite() (render/src/packet_kernel.inc, compiled here exactly as in
// packet_avx512x2.cpp) over one 32^3 brick of gradient records that stays in L1/L2, with every
// lane sampling and shading at every step: no traversal, no empty space, no leaf test, no lane
// refills, no segment queue, no prefetch. What it measures is the cost of the reconstruction,
// classification, Blinn-Phong shading and compositing that every sample of the reference
// renderer needs, so no traversal scheme built on this per-sample code can beat it.
//
// Not built or tested by the project. Build and run from the repository root:
//   g++ -std=c++20 -O3 -ffp-contract=off -DNDEBUG -Irender/include -Irender/src -Icore/include \
//       docs/experiments/shade-bound.cpp -o /tmp/shade-bound && /tmp/shade-bound
// Arguments: [steps (default 4e6)] [mode: 0 full, 1 no shading (classification only)]
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wuninitialized"
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#include <immintrin.h>
#pragma GCC diagnostic pop

#include <bit>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <random>
#include <type_traits>
#include <variant>
#include <vector>

#include "mono_packet.h"

#pragma GCC push_options
#pragma GCC target("avx512f,avx512bw,avx512dq,avx512vl")
namespace vobj::render::detail::avx512x2 {
namespace {
namespace h {
#include "packet_avx512_ops.inc"
}  // namespace h
#include "packet_x2_ops.inc"
}  // namespace
#include "packet_kernel.inc"

namespace {
[[gnu::noinline]] double bound(const PacketObject& o, std::uint64_t steps, float& sink) {
  const ObjectKernel<std::int16_t> K(o);
  Lanes L;
  std::memset(&L, 0, sizeof(L));
  // 32 rays through the brick along an oblique direction, origins spread over y and z.
  const glm::vec3 d = glm::normalize(glm::vec3(1.0f, 0.31f, 0.17f));
  for (int l = 0; l < N; ++l) {
    L.ox[l] = 2.25f;
    L.oy[l] = 2.0f + 0.73f * float(l % 8);
    L.oz[l] = 2.0f + 1.37f * float(l / 8);
    L.dx[l] = d.x;
    L.dy[l] = d.y;
    L.dz[l] = d.z;
    L.tx[l] = -d.x;
    L.ty[l] = -d.y;
    L.tz[l] = -d.z;
  }
  const auto t0 = std::chrono::steady_clock::now();
  int k = 0;
  float acc = 0.0f;
  for (std::uint64_t s = 0; s < steps; ++s) {
    const V t = set1(0.9f * float(k));  // samples 0.9 voxel apart
    k = k == 20 ? 0 : k + 1;           // stays inside the 32^3 brick
    const V px = add(loadV(L.ox), mul(loadV(L.dx), t));
    const V py = add(loadV(L.oy), mul(loadV(L.dy), t));
    const V pz = add(loadV(L.oz), mul(loadV(L.dz), t));
    const auto q = K.position(px, py, pz);
    V r, g, b, alpha;
    const int contrib = K.shade(q, kAll, loadV(L.tx), loadV(L.ty), loadV(L.tz), r, g, b, alpha);
    L.composite(contrib, r, g, b, alpha);
    if (k == 0) {  // keep the accumulators finite and the work alive
      acc += L.ar[0] + L.aa[N - 1];
      std::memset(L.ar, 0, sizeof(float) * 4 * N);
    }
  }
  const double sec = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  sink = acc;
  return sec;
}
}  // namespace
}  // namespace vobj::render::detail::avx512x2
#pragma GCC pop_options

int main(int argc, char** argv) {
  using namespace vobj::render;
  using namespace vobj::render::detail;
  const std::uint64_t steps = argc > 1 ? std::uint64_t(std::atof(argv[1])) : 4000000;
  const int mode = argc > 2 ? std::atoi(argv[2]) : 0;
  constexpr int B = 32;
  std::mt19937 rng(7);
  std::uniform_int_distribution<int> val(-900, 1500), grad(-300, 300);
  std::vector<std::int16_t> voxels(B * B * B), records(4 * B * B * B);
  for (int i = 0; i < B * B * B; ++i) {
    voxels[std::size_t(i)] = std::int16_t(val(rng));
    records[4 * std::size_t(i)] = voxels[std::size_t(i)];
    for (int c = 1; c < 4; ++c) records[4 * std::size_t(i) + std::size_t(c)] = std::int16_t(grad(rng));
  }
  // A CT-like table: small non-zero opacity everywhere, so every lane composites.
  std::vector<glm::vec4> table(4096);
  for (std::size_t i = 0; i < table.size(); ++i)
    table[i] = glm::vec4(0.8f, 0.6f, 0.5f, 0.002f + 0.01f * float(i % 7) / 7.0f);
  FrameLights lights;
  lights.lights.push_back({true, glm::vec3(0.0f, 0.0f, 1.0f), glm::vec3(1.0f)});
  PacketObject o;
  o.lanes = 32;
  o.type = vobj::VoxelType::Int16;
  o.voxels = voxels.data();
  o.brickShift = 5;
  o.brickStride = glm::ivec3(B * B * B, B * B * B, B * B * B);
  o.dims = glm::ivec3(B);
  o.skip = false;
  o.records = records.data();
  o.regions.push_back({table.data(), int(table.size()), -1024.0f, 4096.0f / 4096.0f, Material{}});
  o.shading = mode != 1;
  o.lights = &lights;
  float sink = 0.0f;
  avx512x2::bound(o, steps / 20, sink);  // warm-up
  double best = 1e30;
  for (int run = 0; run < 5; ++run) best = std::min(best, avx512x2::bound(o, steps, sink));
  const double samples = double(steps) * 32.0;
  std::printf("mode %d: %.0f steps of 32 lanes in %.3f s (best of 5): %.1f M shaded samples/s, %.1f ns per 32-lane step (sink %g)\n",
              mode, double(steps), best, samples / best / 1e6, best / double(steps) * 1e9, double(sink));
}
