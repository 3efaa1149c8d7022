// shadeBound() (kernel_bound_packet.h) for every Highway target: the packet kernels of
// packet_kernel-inl.h driven without traversal, dispatched to the target packet_kernel.cpp chose.
#include "kernels/kernel_bound_packet.h"

#undef HWY_TARGET_INCLUDE
#define HWY_TARGET_INCLUDE "kernels/kernel_bound_packet.cpp"
#include "hwy/foreach_target.h"  // IWYU pragma: keep

#include <chrono>
#include <cmath>

#include "hwy/highway.h"
#include "kernels/packet_kernel-inl.h"

#if HWY_TARGET != HWY_SCALAR  // see packet_kernel-inl.h
HWY_BEFORE_NAMESPACE();
namespace vobj::render::detail::HWY_NAMESPACE {

template <int U>
void bound(const PacketObject& o, const BoundCase& c, BoundCounts& out) {
  using K_ = ObjectKernel<U, std::int16_t>;
  constexpr int N = K_::N;
  const K_ K(o);
  Lanes<U> L;
  std::memset(&L, 0, sizeof(L));
  const unsigned work =
      c.workLanes <= 0 || c.workLanes >= N ? K_::kAll : unsigned((std::uint64_t(1) << c.workLanes) - 1);
  std::uint64_t shaded = 0, steps = 0;
  float sink = 0.0f;
  // One step: the sample at t of every lane, shaded and composited as run() does.
  const auto step = [&](float t) __attribute__((always_inline)) {
    V<U> px, py, pz;
    L.position(set1<U>(t), px, py, pz);
    const auto q = K.position(px, py, pz);
    V<U> r, g, b, alpha;
    const unsigned contrib = K.shade(q, work, loadV<U>(L.tx), loadV<U>(L.ty), loadV<U>(L.tz), r, g, b, alpha);
    if (contrib) L.composite(contrib, r, g, b, alpha);
    shaded += unsigned(std::popcount(contrib));
    ++steps;
  };
  const auto drain = [&] {  // keeps the accumulators alive and far from saturation
    sink += L.ar[0] + L.aa[N - 1];
    std::memset(L.ar, 0, sizeof(L.ar));
    std::memset(L.ag, 0, sizeof(L.ag));
    std::memset(L.ab, 0, sizeof(L.ab));
    std::memset(L.aa, 0, sizeof(L.aa));
  };
  const auto t0 = std::chrono::steady_clock::now();
  if (!c.streaming) {
    // Rays along (1, 0.31, 0.17), origins spread over y and z, 21 samples 0.9 voxel apart: every
    // position stays inside the first 32^3 brick.
    const float n = std::sqrt(1.0f + 0.31f * 0.31f + 0.17f * 0.17f);
    for (int l = 0; l < N; ++l) {
      L.ox[l] = 2.25f;
      L.oy[l] = 2.0f + 0.73f * float(l % 8);
      L.oz[l] = 2.0f + 1.37f * float(l / 8);
      L.dx[l] = 1.0f / n;
      L.dy[l] = 0.31f / n;
      L.dz[l] = 0.17f / n;
      L.tx[l] = -L.dx[l];
      L.ty[l] = -L.dy[l];
      L.tz[l] = -L.dz[l];
    }
    int k = 0;
    for (std::uint64_t s = 0; s < c.steps; ++s) {
      step(0.9f * float(k));
      if (++k == 21) {
        k = 0;
        drain();
      }
    }
  } else {
    for (int l = 0; l < N; ++l) {
      L.dx[l] = 1.0f;
      L.tx[l] = -1.0f;
    }
    for (int bz = 0; bz < c.bricks.z; ++bz)
      for (int by = 0; by < c.bricks.y; ++by)
        for (int bx = 0; bx < c.bricks.x; ++bx)
          for (int batch = 0; batch < 1024 / N; ++batch) {
            for (int l = 0; l < N; ++l) {
              const int ray = batch * N + l;
              L.ox[l] = float(32 * bx) + 0.3f;
              // 1024 rays over the brick's face, every cell interior (records) in the last brick too.
              L.oy[l] = float(32 * by) + float(ray % 32) * 0.96875f + 0.4f;
              L.oz[l] = float(32 * bz) + float(ray / 32) * 0.96875f + 0.45f;
            }
            for (int k = 0; k < 31; ++k) {
              if (c.prefetch && (k & 1) == 0) {
                V<U> ax, ay, az;
                L.position(set1<U>(0.98f * float(k + kPrefetchSteps)), ax, ay, az);
                K.prefetch(ax, loadV<U>(L.oy), loadV<U>(L.oz));
              }
              step(0.98f * float(k));
            }
            drain();
          }
  }
  out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  drain();
  out.steps = steps;
  out.shaded = shaded;
  out.recordSamples = K.recordSamples;
  out.sink = sink;
}

void ShadeBound(const PacketObject& o, const BoundCase& c, BoundCounts& out) {
  if (o.lanes == kV)
    bound<1>(o, c, out);
  else
    bound<2>(o, c, out);
}

}  // namespace vobj::render::detail::HWY_NAMESPACE
HWY_AFTER_NAMESPACE();
#else
namespace vobj::render::detail::HWY_NAMESPACE {
void ShadeBound(const PacketObject&, const BoundCase&, BoundCounts&) {}
}  // namespace vobj::render::detail::HWY_NAMESPACE
#endif

#if HWY_ONCE
namespace vobj::render::detail {

HWY_EXPORT(ShadeBound);

void shadeBound(const PacketObject& o, const BoundCase& c, BoundCounts& out) {
  if (!packetKernelAvailable()) return;  // also makes the choice of target before the dispatch
  HWY_DYNAMIC_DISPATCH(ShadeBound)(o, c, out);
}

}  // namespace vobj::render::detail
#endif  // HWY_ONCE
