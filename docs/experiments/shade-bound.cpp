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
// Arguments: [steps (default 4e6)] [mode (0 and 1 take [working lanes, default 32])]: [mode: 0 full, 1 no shading (classification only),
//             2 / 3 a 512 x 512 x 128 volume's records streamed brick by brick with / without prefetch]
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
[[gnu::noinline]] double bound(const PacketObject& o, std::uint64_t steps, float& sink, int workLanes = N) {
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
    const int work = workLanes >= N ? kAll : int((1u << workLanes) - 1u);
    const int contrib = K.shade(q, work, loadV(L.tx), loadV(L.ty), loadV(L.tz), r, g, b, alpha);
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
// The same work over a volume of `bricks` (x, y, z) bricks of 32^3 records in the bricked layout,
// brick after brick in x, then y, then z: in each brick 1024 rays along +x (one per voxel column,
// as at 512x512 on a 512^2 CT), 32 at a time, each taking 32 samples 0.98 voxel apart. Every lane
// samples and shades; the records stream from memory once per brick, as in the brick-wise
// traversal. `prefetch`: the kernel's software prefetch, 6 samples ahead on every other step.
[[gnu::noinline]] double streamBound(const PacketObject& o, glm::ivec3 bricks, bool prefetch, std::uint64_t& steps,
                                     float& sink) {
  const ObjectKernel<std::int16_t> K(o);
  Lanes L;
  std::memset(&L, 0, sizeof(L));
  for (int l = 0; l < N; ++l) {
    L.dx[l] = 1.0f;
    L.tx[l] = -1.0f;
  }
  steps = 0;
  float acc = 0.0f;
  const auto t0 = std::chrono::steady_clock::now();
  for (int bz = 0; bz < bricks.z; ++bz)
    for (int by = 0; by < bricks.y; ++by)
      for (int bx = 0; bx < bricks.x; ++bx)
        for (int batch = 0; batch < 1024 / N; ++batch) {
          for (int l = 0; l < N; ++l) {
            const int ray = batch * N + l;
            L.ox[l] = float(32 * bx) + 0.3f;
            L.oy[l] = float(32 * by + ray % 32) + 0.4f;
            L.oz[l] = float(32 * bz + ray / 32) + 0.45f;
          }
          for (int k = 0; k < 31; ++k, ++steps) {
            const V t = set1(0.98f * float(k));
            const V px = add(loadV(L.ox), mul(loadV(L.dx), t));
            const V py = add(loadV(L.oy), mul(loadV(L.dy), t));
            const V pz = add(loadV(L.oz), mul(loadV(L.dz), t));
            if (prefetch && (k & 1) == 0) {
              const V ta = set1(0.98f * float(k + 6));
              K.prefetch(add(loadV(L.ox), mul(loadV(L.dx), ta)), py, pz);
            }
            const auto q = K.position(px, py, pz);
            V r, g, b, alpha;
            const int contrib = K.shade(q, kAll, loadV(L.tx), loadV(L.ty), loadV(L.tz), r, g, b, alpha);
            L.composite(contrib, r, g, b, alpha);
          }
          acc += L.ar[0] + L.aa[N - 1];
          std::memset(L.ar, 0, sizeof(float) * 4 * N);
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
  if (mode >= 2) {  // 2: stream a 512 x 512 x 128 volume's records brick by brick, with prefetch; 3: without
    const glm::ivec3 bricks(16, 16, 4);
    const glm::ivec3 dims = bricks * B;
    const std::size_t n = std::size_t(dims.x) * std::size_t(dims.y) * std::size_t(dims.z);
    std::vector<std::int16_t> big(4 * n);
    for (std::size_t i = 0; i < n; ++i) {  // brick-major storage: any values will do, in range
      big[4 * i] = std::int16_t(val(rng));
      for (std::size_t c = 1; c < 4; ++c) big[4 * i + c] = std::int16_t(grad(rng));
    }
    o.records = big.data();
    o.voxels = big.data();
    o.dims = dims;
    o.brickStride = glm::ivec3(B * B * B, B * B * B * bricks.x, B * B * B * bricks.x * bricks.y);
    double best = 1e30;
    std::uint64_t st = 0;
    for (int run = 0; run < 3; ++run) best = std::min(best, avx512x2::streamBound(o, bricks, mode == 2, st, sink));
    std::printf("mode %d: %llu steps of 32 lanes over %zu MiB of records in %.3f s (best of 3): %.1f M shaded samples/s, %.1f ns per 32-lane step (sink %g)\n",
                mode, static_cast<unsigned long long>(st), 8 * n >> 20, best, double(st) * 32.0 / best / 1e6,
                best / double(st) * 1e9, double(sink));
    return 0;
  }
  avx512x2::bound(o, steps / 20, sink);  // warm-up
  double best = 1e30;
  const int workLanes = argc > 3 ? std::atoi(argv[3]) : 32;
  for (int run = 0; run < 5; ++run) best = std::min(best, avx512x2::bound(o, steps, sink, workLanes));
  const double samples = double(steps) * double(workLanes);
  std::printf("%d of 32 lanes working: ", workLanes);
  std::printf("mode %d: %.0f steps of 32 lanes in %.3f s (best of 5): %.1f M shaded samples/s, %.1f ns per 32-lane step (sink %g)\n",
              mode, double(steps), best, samples / best / 1e6, best / double(steps) * 1e9, double(sink));
}
