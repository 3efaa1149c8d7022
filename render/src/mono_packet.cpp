// Packet kernels of the segmented renderer for mono and multi segments (mono_packet.h). Only the
// functions between the target pragmas use AVX2; everything included above them is compiled for
// the baseline target, so no inline function of a shared header is ever emitted with AVX2
// instructions.
#include "mono_packet.h"

#include <immintrin.h>

#include <bit>
#include <cstdlib>
#include <cstring>
#include <variant>

namespace vobj::render::detail {

bool packetKernelAvailable() {
  static const bool ok = [] {
    const char* env = std::getenv("VOBJ_SIMD");
    if (env && std::strcmp(env, "0") == 0) return false;
#if defined(__x86_64__) || defined(__i386__)
    __builtin_cpu_init();
    return __builtin_cpu_supports("avx2") != 0;
#else
    return false;
#endif
  }();
  return ok;
}

bool packetObject(const PreparedObject& o, const BrickedVolume& bricked, const GradientRecords* records,
                  const ObjectVisibility& vis, bool skipEmpty, const FrameLights& lights, PacketObject& out) {
  if (o.regions.empty() || o.regions.size() > 65535) return false;
  if (bricked.offX32() == nullptr) return false;
  if (lights.lights.size() > 8) return false;
  out.regions.clear();
  for (const PreparedRegion& r : o.regions) {
    const float s = r.material.shininess;
    if (!(s >= 0.0f && s <= 1024.0f) || s != float(int(s))) return false;
    PacketObject::Region pr;
    pr.table = r.table.entries();
    pr.tableSize = r.table.size();
    pr.tableLo = r.table.domainLo();
    pr.tableScale = r.table.scale();
    pr.material = r.material;
    if (pr.tableSize < 2) {  // an empty table: lookup() gives 0; a two-entry zero table does too
      static const glm::vec4 transparent[2] = {glm::vec4(0.0f), glm::vec4(0.0f)};
      pr.table = transparent;
      pr.tableSize = 2;
      pr.tableLo = 0.0f;
      pr.tableScale = 0.0f;
    }
    out.regions.push_back(pr);
  }
  out.labelled = o.labels != nullptr;
  if (out.labelled) {
    const glm::ivec3 d = o.labelAccess.dims;
    if (double(d.x) * d.y * d.z >= double(1u << 31)) return false;
    out.labels = o.labelAccess;
    out.regionOfLabel = o.regionOfLabel.data();
    out.regionOfLabelSize = int(std::min<std::size_t>(o.regionOfLabel.size(), std::size_t(1) << 30));
  }
  out.type = bricked.type();
  out.voxels = bricked.data<std::byte>();
  const int b3 = 1 << (3 * bricked.brickShift());
  out.brickStride = {b3, bricked.bricks().x * b3, bricked.bricks().x * bricked.bricks().y * b3};
  out.dims = bricked.dims();
  out.leafBits = vis.leafBits();
  out.leafShift = vis.leafShift;
  out.leafNodes = vis.leafNodes;
  out.skip = skipEmpty;
  out.brickShift = bricked.brickShift();
  out.records = records && records->available() ? records->data() : nullptr;
  out.recordsUnsigned = records && records->unsignedValue();
  out.slope = o.rescaleSlope;
  out.icpt = o.rescaleIntercept;
  out.shading = o.shading;
  out.gradientToWorld = o.gradientToWorld;
  out.lights = &lights;
  return true;
}

}  // namespace vobj::render::detail

#if defined(__x86_64__)
#pragma GCC push_options
#pragma GCC target("avx2")

namespace vobj::render::detail {
namespace {

using V = __m256;
using I = __m256i;

// prefetch(): how many steps ahead of a lane's sample its voxels are prefetched (6: the fastest
// of 1, 2, 3, 4, 6, 10 in `vobj bench layout`, docs/performance.md).
constexpr int kPrefetchSteps = 6;

[[gnu::always_inline]] inline V add(V a, V b) { return _mm256_add_ps(a, b); }
[[gnu::always_inline]] inline V sub(V a, V b) { return _mm256_sub_ps(a, b); }
[[gnu::always_inline]] inline V mul(V a, V b) { return _mm256_mul_ps(a, b); }
[[gnu::always_inline]] inline V set1(float x) { return _mm256_set1_ps(x); }
// kernels.h's lerp(): a + (b - a) * f, no fused multiply-add.
[[gnu::always_inline]] inline V lerp(V a, V b, V f) { return add(a, mul(sub(b, a), f)); }
[[gnu::always_inline]] inline V sel(V mask, V a, V b) { return _mm256_blendv_ps(b, a, mask); }  // mask ? a : b
[[gnu::always_inline]] inline I clampI(I v, I lo, I hi) { return _mm256_min_epi32(_mm256_max_epi32(v, lo), hi); }
[[gnu::always_inline]] inline int bits(V m) { return _mm256_movemask_ps(m); }
[[gnu::always_inline]] inline V asV(I m) { return _mm256_castsi256_ps(m); }
// (a.x*b.x + a.y*b.y) + a.z*b.z, glm::dot's order.
[[gnu::always_inline]] inline V dot3(V ax, V ay, V az, V bx, V by, V bz) {
  return add(add(mul(ax, bx), mul(ay, by)), mul(az, bz));
}

// detail::floorF(): float(int(x)), minus one where that exceeds x.
[[gnu::always_inline]] inline V floorV(V x) {
  const V t = _mm256_cvtepi32_ps(_mm256_cvttps_epi32(x));
  return sel(_mm256_cmp_ps(t, x, _CMP_GT_OQ), sub(t, set1(1.0f)), t);
}

// samplePosition()'s t = float(double(k) * step) for 8 sample indices.
[[gnu::always_inline]] inline V sampleT(I k, __m256d step) {
  const __m256d lo = _mm256_mul_pd(_mm256_cvtepi32_pd(_mm256_castsi256_si128(k)), step);
  const __m256d hi = _mm256_mul_pd(_mm256_cvtepi32_pd(_mm256_extracti128_si256(k, 1)), step);
  return _mm256_set_m128(_mm256_cvtpd_ps(hi), _mm256_cvtpd_ps(lo));
}

// Gathers as eight scalar loads: on the AMD cores this was measured on, vpgatherdd ymm costs
// about 4.3 ns per instruction against about 2 ns for eight loads and inserts (docs/performance.md).
template <class E, int Scale>
[[gnu::always_inline]] inline I gather32(const void* base, I idx) {
  const char* b = static_cast<const char*>(base);
  const __m128i lo = _mm256_castsi256_si128(idx), hi = _mm256_extracti128_si256(idx, 1);
  const auto ld = [b](long i) {
    std::int32_t v;
    std::memcpy(&v, b + i * Scale, 4);
    return v;
  };
  const long long q0 = _mm_cvtsi128_si64(lo), q1 = _mm_extract_epi64(lo, 1);
  const long long q2 = _mm_cvtsi128_si64(hi), q3 = _mm_extract_epi64(hi, 1);
  __m128i r0 = _mm_cvtsi32_si128(ld(std::int32_t(q0)));
  r0 = _mm_insert_epi32(r0, ld(std::int32_t(q0 >> 32)), 1);
  r0 = _mm_insert_epi32(r0, ld(std::int32_t(q1)), 2);
  r0 = _mm_insert_epi32(r0, ld(std::int32_t(q1 >> 32)), 3);
  __m128i r1 = _mm_cvtsi32_si128(ld(std::int32_t(q2)));
  r1 = _mm_insert_epi32(r1, ld(std::int32_t(q2 >> 32)), 1);
  r1 = _mm_insert_epi32(r1, ld(std::int32_t(q3)), 2);
  r1 = _mm_insert_epi32(r1, ld(std::int32_t(q3 >> 32)), 3);
  return _mm256_set_m128i(r1, r0);
}
// Eight loads of exactly one E each (sign- or zero-extended to 32 bits): for storage without
// padding (label volumes).
template <class E>
[[gnu::always_inline]] inline I gatherExact(const void* base, I idx) {
  const E* b = static_cast<const E*>(base);
  alignas(32) std::int32_t ii[8];
  _mm256_store_si256(reinterpret_cast<I*>(ii), idx);
  std::int32_t v[8];
  for (int l = 0; l < 8; ++l) {
    if constexpr (std::is_same_v<E, float>)
      v[l] = std::bit_cast<std::int32_t>(b[ii[l]]);
    else
      v[l] = std::int32_t(b[ii[l]]);
  }
  return _mm256_setr_epi32(v[0], v[1], v[2], v[3], v[4], v[5], v[6], v[7]);
}

[[gnu::always_inline]] inline V gatherPs(const float* base, I idx) {
  return _mm256_castsi256_ps(gather32<float, 4>(base, idx));
}

// 8x8 transpose: afterwards r[c][l] is the former r[l][c].
[[gnu::always_inline]] inline void transpose8(V* r) {
  const V t0 = _mm256_unpacklo_ps(r[0], r[1]), t1 = _mm256_unpackhi_ps(r[0], r[1]);
  const V t2 = _mm256_unpacklo_ps(r[2], r[3]), t3 = _mm256_unpackhi_ps(r[2], r[3]);
  const V t4 = _mm256_unpacklo_ps(r[4], r[5]), t5 = _mm256_unpackhi_ps(r[4], r[5]);
  const V t6 = _mm256_unpacklo_ps(r[6], r[7]), t7 = _mm256_unpackhi_ps(r[6], r[7]);
  const V u0 = _mm256_shuffle_ps(t0, t2, 0x44), u1 = _mm256_shuffle_ps(t0, t2, 0xEE);
  const V u2 = _mm256_shuffle_ps(t1, t3, 0x44), u3 = _mm256_shuffle_ps(t1, t3, 0xEE);
  const V u4 = _mm256_shuffle_ps(t4, t6, 0x44), u5 = _mm256_shuffle_ps(t4, t6, 0xEE);
  const V u6 = _mm256_shuffle_ps(t5, t7, 0x44), u7 = _mm256_shuffle_ps(t5, t7, 0xEE);
  r[0] = _mm256_permute2f128_ps(u0, u4, 0x20);
  r[1] = _mm256_permute2f128_ps(u1, u5, 0x20);
  r[2] = _mm256_permute2f128_ps(u2, u6, 0x20);
  r[3] = _mm256_permute2f128_ps(u3, u7, 0x20);
  r[4] = _mm256_permute2f128_ps(u0, u4, 0x31);
  r[5] = _mm256_permute2f128_ps(u1, u5, 0x31);
  r[6] = _mm256_permute2f128_ps(u2, u6, 0x31);
  r[7] = _mm256_permute2f128_ps(u3, u7, 0x31);
}

// One row of a cell's corner records (GradientRecords) for 8 lanes: the records of voxels x0 and
// x1 of the row at addresses a0 and a1 (x1 = x0 + 1 in memory for every lane when `adjacent`:
// one 16-byte load per lane). Out: P[0] = (v, Dx) of x0, P[1] = (Dy, Dz) of x0, P[2], P[3] the
// same of x1; in each, the low 128 bits hold the first channel of lanes 0..7 as int16, the high
// 128 bits the second.
[[gnu::always_inline]] inline void recordRow(const std::int16_t* rec, I a0, I a1, bool adjacent, I* P) {
  alignas(32) std::int32_t i0[8], i1[8];
  _mm256_store_si256(reinterpret_cast<I*>(i0), a0);
  const auto at = [rec](std::int32_t a) { return rec + 4 * std::ptrdiff_t(a); };
  I y[4];
  if (adjacent) {
    for (int l = 0; l < 4; ++l)
      y[l] = _mm256_loadu2_m128i(reinterpret_cast<const __m128i*>(at(i0[l + 4])),
                                 reinterpret_cast<const __m128i*>(at(i0[l])));
  } else {
    _mm256_store_si256(reinterpret_cast<I*>(i1), a1);
    const auto two = [&](int l) {
      const __m128d lo = _mm_castsi128_pd(_mm_loadl_epi64(reinterpret_cast<const __m128i*>(at(i0[l]))));
      return _mm_castpd_si128(_mm_loadh_pd(lo, reinterpret_cast<const double*>(at(i1[l]))));
    };
    for (int l = 0; l < 4; ++l) y[l] = _mm256_set_m128i(two(l + 4), two(l));
  }
  // y[l]: lane l (low half) and lane l + 4 (high half), 8 int16 each: v, Dx, Dy, Dz of x0, of x1.
  const I A = _mm256_unpacklo_epi16(y[0], y[1]), B = _mm256_unpackhi_epi16(y[0], y[1]);
  const I C = _mm256_unpacklo_epi16(y[2], y[3]), D = _mm256_unpackhi_epi16(y[2], y[3]);
  P[0] = _mm256_permute4x64_epi64(_mm256_unpacklo_epi32(A, C), 0xD8);
  P[1] = _mm256_permute4x64_epi64(_mm256_unpackhi_epi32(A, C), 0xD8);
  P[2] = _mm256_permute4x64_epi64(_mm256_unpacklo_epi32(B, D), 0xD8);
  P[3] = _mm256_permute4x64_epi64(_mm256_unpackhi_epi32(B, D), 0xD8);
}
[[gnu::always_inline]] inline V lo16(I p) { return _mm256_cvtepi32_ps(_mm256_cvtepi16_epi32(_mm256_castsi256_si128(p))); }
[[gnu::always_inline]] inline V lo16u(I p) { return _mm256_cvtepi32_ps(_mm256_cvtepu16_epi32(_mm256_castsi256_si128(p))); }
[[gnu::always_inline]] inline V hi16(I p) { return _mm256_cvtepi32_ps(_mm256_cvtepi16_epi32(_mm256_extracti128_si256(p, 1))); }

template <class T>
[[gnu::always_inline]] inline V gatherVoxel(const T* base, I addr) {
  if constexpr (std::is_same_v<T, float>) {
    return gatherPs(base, addr);
  } else {
    // 4-byte loads at 1- or 2-byte voxels (the storage is padded, BrickedVolume::offX32()).
    const I raw = gather32<T, int(sizeof(T))>(base, addr);
    I v;
    if constexpr (std::is_same_v<T, std::int16_t>)
      v = _mm256_srai_epi32(_mm256_slli_epi32(raw, 16), 16);
    else if constexpr (std::is_same_v<T, std::uint16_t>)
      v = _mm256_and_si256(raw, _mm256_set1_epi32(0xFFFF));
    else
      v = _mm256_and_si256(raw, _mm256_set1_epi32(0xFF));
    return _mm256_cvtepi32_ps(v);
  }
}

// One axis of BrickedVolume::address(): (i >> s) * stride + ((i & (B - 1)) << local).
struct AxisOffset {
  __m128i s, local;
  I mask, stride;
  [[gnu::always_inline]] I operator()(I i) const {
    return _mm256_add_epi32(_mm256_mullo_epi32(_mm256_sra_epi32(i, s), stride),
                            _mm256_sll_epi32(_mm256_and_si256(i, mask), local));
  }
};

// Lane state, one segment per lane.
struct alignas(32) Lanes {
  float ox[8], oy[8], oz[8], dx[8], dy[8], dz[8];
  float ar[8], ag[8], ab[8], aa[8];
  float tx[8], ty[8], tz[8];
  std::int32_t k[8], kEnd[8];
  std::uint32_t seg[8], pixel[8];

  // Lane l takes the ray state of `pixel`: accumulated colour, direction to the viewer, samples.
  void start(int l, const PacketRays& rays, std::uint32_t px, std::int64_t k0, std::int64_t k1) {
    const glm::vec4& a = rays.acc[px];
    ar[l] = a.r;
    ag[l] = a.g;
    ab[l] = a.b;
    aa[l] = a.a;
    const glm::vec3& t = rays.toViewer[px];
    tx[l] = t.x;
    ty[l] = t.y;
    tz[l] = t.z;
    k[l] = std::int32_t(k0);
    kEnd[l] = std::int32_t(k1);
    pixel[l] = px;
  }
  // Eq. 1 for the lanes in `contrib`: acc += (1 - acc.a) * (rgb * alpha, alpha) (compositeOver()).
  [[gnu::always_inline]] void composite(int contrib, V r, V g, V b, V alpha) {
    const V cm = asV(_mm256_cmpgt_epi32(
        _mm256_and_si256(_mm256_set1_epi32(contrib), _mm256_setr_epi32(1, 2, 4, 8, 16, 32, 64, 128)),
        _mm256_setzero_si256()));
    const V a0 = _mm256_load_ps(aa);
    const V w = sub(set1(1.0f), a0);
    _mm256_store_ps(ar, sel(cm, add(_mm256_load_ps(ar), mul(w, mul(r, alpha))), _mm256_load_ps(ar)));
    _mm256_store_ps(ag, sel(cm, add(_mm256_load_ps(ag), mul(w, mul(g, alpha))), _mm256_load_ps(ag)));
    _mm256_store_ps(ab, sel(cm, add(_mm256_load_ps(ab), mul(w, mul(b, alpha))), _mm256_load_ps(ab)));
    _mm256_store_ps(aa, sel(cm, add(a0, mul(w, alpha)), a0));
  }
};

// One object's constants and the evaluation of 8 lanes' samples of it: reconstruction,
// classification and shading, as sampleObject() / classifyShade() / shadeInline() do per sample.
template <class T>
struct ObjectKernel {
  const PacketObject& o;
  const T* base;
  I n1, nx, ny, nz, loX, hiX, hiY, hiZ, one, two, bmask, lnx, lny, lmx, lmy, lmz, lsy, lsz;
  __m128i bshift, lshift;
  AxisOffset offX, offY, offZ;
  V zero, onef, slope, icpt;
  std::ptrdiff_t rowOffset[12] = {};  // prefetch(): byte offsets of the rows from a cell's first voxel
  mutable std::uint64_t recordSamples = 0;  // samples shade() reconstructed from the records
  explicit ObjectKernel(const PacketObject& obj) : o(obj), base(static_cast<const T*>(obj.voxels)) {
    n1 = _mm256_setzero_si256();
    nx = _mm256_set1_epi32(o.dims.x - 1);
    ny = _mm256_set1_epi32(o.dims.y - 1);
    nz = _mm256_set1_epi32(o.dims.z - 1);
    loX = _mm256_set1_epi32(-2);
    hiX = _mm256_set1_epi32(o.dims.x + 1);
    hiY = _mm256_set1_epi32(o.dims.y + 1);
    hiZ = _mm256_set1_epi32(o.dims.z + 1);
    one = _mm256_set1_epi32(1);
    two = _mm256_set1_epi32(2);
    bshift = _mm_cvtsi32_si128(o.brickShift);
    lshift = _mm_cvtsi32_si128(o.leafShift);
    bmask = _mm256_set1_epi32((1 << o.brickShift) - 1);
    offX = {bshift, _mm_cvtsi32_si128(0), bmask, _mm256_set1_epi32(o.brickStride.x)};
    offY = {bshift, bshift, bmask, _mm256_set1_epi32(o.brickStride.y)};
    offZ = {bshift, _mm_cvtsi32_si128(2 * o.brickShift), bmask, _mm256_set1_epi32(o.brickStride.z)};
    lnx = _mm256_set1_epi32(o.leafNodes.x);
    lny = _mm256_set1_epi32(o.leafNodes.y);
    // Label volume: nearest voxel of p (LabelAccessor::at()).
    lmx = _mm256_set1_epi32(o.labels.dims.x - 1);
    lmy = _mm256_set1_epi32(o.labels.dims.y - 1);
    lmz = _mm256_set1_epi32(o.labels.dims.z - 1);
    lsy = _mm256_set1_epi32(int(o.labels.strideY));
    lsz = _mm256_set1_epi32(int(o.labels.strideZ));
    zero = _mm256_setzero_ps();
    onef = set1(1.0f);
    slope = set1(o.slope);
    icpt = set1(o.icpt);
    const std::ptrdiff_t B = std::ptrdiff_t(1) << o.brickShift;
    const std::ptrdiff_t ry = (o.records ? 8 : std::ptrdiff_t(sizeof(T))) * B, rz = ry * B;
    if (o.records) {
      rowOffset[0] = 0;
      rowOffset[1] = ry;
      rowOffset[2] = rz;
      rowOffset[3] = ry + rz;
    } else {
      int n = 0;
      for (int z = 0; z < 2; ++z)
        for (int y = -1; y <= 2; ++y) rowOffset[n++] = y * ry + z * rz;
      rowOffset[n++] = -rz;
      rowOffset[n++] = ry - rz;
      rowOffset[n++] = 2 * rz;
      rowOffset[n++] = ry + 2 * rz;
    }
  }

  // Floors, limited and clamped indices of positions p (detail::axis(), cellOf()).
  struct Pos {
    V px, py, pz, flx, fly, flz;
    I ix, iy, iz, ax, ay, az;
  };
  [[gnu::always_inline]] Pos position(V px, V py, V pz) const {
    Pos q;
    q.px = px;
    q.py = py;
    q.pz = pz;
    q.flx = floorV(px);
    q.fly = floorV(py);
    q.flz = floorV(pz);
    q.ix = clampI(_mm256_cvttps_epi32(q.flx), loX, hiX);
    q.iy = clampI(_mm256_cvttps_epi32(q.fly), loX, hiY);
    q.iz = clampI(_mm256_cvttps_epi32(q.flz), loX, hiZ);
    // Axis indices: m = cl(i - 1), a = cl(i) (the cell, cellOf()), b = cl(i + 1), c = cl(i + 2).
    q.ax = clampI(q.ix, n1, nx);
    q.ay = clampI(q.iy, n1, ny);
    q.az = clampI(q.iz, n1, nz);
    return q;
  }

  // Lanes of `mask` whose cell's octree leaf is visible (all of them without empty-space skipping).
  [[gnu::always_inline]] int leafVisible(const Pos& q, int mask) const {
    if (!o.skip) return mask;
    const I leaf = _mm256_add_epi32(
        _mm256_sra_epi32(q.ax, lshift),
        _mm256_mullo_epi32(lnx, _mm256_add_epi32(_mm256_sra_epi32(q.ay, lshift),
                                                 _mm256_mullo_epi32(lny, _mm256_sra_epi32(q.az, lshift)))));
    const I lb = _mm256_and_si256(gather32<std::uint8_t, 1>(o.leafBits, leaf), _mm256_set1_epi32(0xFF));
    return mask & ~bits(asV(_mm256_cmpeq_epi32(lb, _mm256_setzero_si256())));
  }

  // Prefetches what shade() will read for positions p: the four corner-record rows of the cell
  // (records), else the twelve voxel rows of the value and the gradient (rows y - 1 .. y + 2 at
  // z and z + 1, rows y and y + 1 at z - 1 and z + 2). Rows across a brick border are missed
  // (a prefetch of a wrong line is harmless); positions outside the grid are clamped.
  [[gnu::always_inline]] void prefetch(V px, V py, V pz) const {
    const I a = _mm256_add_epi32(
        offX(clampI(_mm256_cvttps_epi32(px), n1, nx)),
        _mm256_add_epi32(offY(clampI(_mm256_cvttps_epi32(py), n1, ny)), offZ(clampI(_mm256_cvttps_epi32(pz), n1, nz))));
    alignas(32) std::int32_t ai[8];
    _mm256_store_si256(reinterpret_cast<I*>(ai), a);
    if (o.records) {
      // Integer address arithmetic: a row offset may point outside the allocation.
      const std::uintptr_t rb = reinterpret_cast<std::uintptr_t>(o.records);
      for (int l = 0; l < 8; ++l) {
        const std::uintptr_t p = rb + 8 * std::uintptr_t(std::uint32_t(ai[l]));
        for (int r = 0; r < 4; ++r) _mm_prefetch(reinterpret_cast<const char*>(p + std::uintptr_t(rowOffset[r])), _MM_HINT_T0);
      }
    } else {
      const std::uintptr_t vb = reinterpret_cast<std::uintptr_t>(o.voxels);
      for (int l = 0; l < 8; ++l) {
        const std::uintptr_t p = vb + sizeof(T) * std::uintptr_t(std::uint32_t(ai[l]));
        for (int r = 0; r < 12; ++r) _mm_prefetch(reinterpret_cast<const char*>(p + std::uintptr_t(rowOffset[r])), _MM_HINT_T0);
      }
    }
  }

  // Lanes of `work` with non-zero alpha; for them r, g, b (shaded) and alphaOut (opacity).
  [[gnu::always_inline]] int shade(const Pos& q, int work, V tvx, V tvy, V tvz, V& r, V& g, V& b,
                                   V& alphaOut) const {
    const V px = q.px, py = q.py, pz = q.pz, flx = q.flx, fly = q.fly, flz = q.flz;
    const I ix = q.ix, iy = q.iy, iz = q.iz, ax = q.ax, ay = q.ay, az = q.az;
    const LabelAccessor& la = o.labels;
    const glm::mat3& M = o.gradientToWorld;
    const std::vector<FrameLights::L>& lights = o.lights->lights;

    const V fx = sub(px, flx), fy = sub(py, fly), fz = sub(pz, flz);
    // Region of every lane (PreparedObject::regionAt(labelAccess.at(p))), and its table and
    // material as lane vectors; one broadcast when all working lanes share a region.
    alignas(32) std::int32_t reg[8] = {0, 0, 0, 0, 0, 0, 0, 0};
    bool uniform = true;
    if (o.labelled) {
      const V h = set1(0.5f);
      const I qx = clampI(_mm256_cvttps_epi32(floorV(add(px, h))), n1, lmx);
      const I qy = clampI(_mm256_cvttps_epi32(floorV(add(py, h))), n1, lmy);
      const I qz = clampI(_mm256_cvttps_epi32(floorV(add(pz, h))), n1, lmz);
      const I li = _mm256_add_epi32(qx, _mm256_add_epi32(_mm256_mullo_epi32(qy, lsy), _mm256_mullo_epi32(qz, lsz)));
      I lab;
      switch (la.type) {
        case VoxelType::UInt8:
          lab = gatherExact<std::uint8_t>(la.data, li);
          break;
        case VoxelType::Int16:
          lab = gatherExact<std::int16_t>(la.data, li);
          break;
        case VoxelType::UInt16:
          lab = gatherExact<std::uint16_t>(la.data, li);
          break;
        default:
          lab = _mm256_cvttps_epi32(_mm256_castsi256_ps(gatherExact<float>(la.data, li)));
          break;
      }
      alignas(32) std::int32_t labs[8];
      _mm256_store_si256(reinterpret_cast<I*>(labs), lab);
      int first = -1;
      for (int l = 0; l < 8; ++l) {
        const int lv = labs[l];
        reg[l] = lv >= 0 && lv < o.regionOfLabelSize ? o.regionOfLabel[lv] : 0;
        if ((work >> l) & 1) {
          if (first < 0) first = reg[l];
          uniform &= reg[l] == first;
        }
      }
    }
    const PacketObject::Region& r0 = o.regions[std::size_t(reg[std::countr_zero(unsigned(work))])];
    V tLo, tScale, tLast, amb, dif, spc, emr, emg, emb;
    I tMax, shinV = n1;
    const float* tables[8];
    if (uniform) {
      tLo = set1(r0.tableLo);
      tScale = set1(r0.tableScale);
      tLast = set1(float(r0.tableSize - 1));
      tMax = _mm256_set1_epi32(r0.tableSize - 2);
      amb = set1(r0.material.ambient);
      dif = set1(r0.material.diffuse);
      spc = set1(r0.material.specular);
      emr = set1(r0.material.emissive.r);
      emg = set1(r0.material.emissive.g);
      emb = set1(r0.material.emissive.b);
      for (int l = 0; l < 8; ++l) tables[l] = reinterpret_cast<const float*>(r0.table);
    } else {
      alignas(32) float f[9][8];
      alignas(32) std::int32_t n[2][8];
      for (int l = 0; l < 8; ++l) {
        const PacketObject::Region& rg = o.regions[std::size_t(reg[l])];
        f[0][l] = rg.tableLo;
        f[1][l] = rg.tableScale;
        f[2][l] = float(rg.tableSize - 1);
        f[3][l] = rg.material.ambient;
        f[4][l] = rg.material.diffuse;
        f[5][l] = rg.material.specular;
        f[6][l] = rg.material.emissive.r;
        f[7][l] = rg.material.emissive.g;
        f[8][l] = rg.material.emissive.b;
        n[0][l] = rg.tableSize - 2;
        n[1][l] = int(rg.material.shininess);
        tables[l] = reinterpret_cast<const float*>(rg.table);
      }
      tLo = _mm256_load_ps(f[0]);
      tScale = _mm256_load_ps(f[1]);
      tLast = _mm256_load_ps(f[2]);
      amb = _mm256_load_ps(f[3]);
      dif = _mm256_load_ps(f[4]);
      spc = _mm256_load_ps(f[5]);
      emr = _mm256_load_ps(f[6]);
      emg = _mm256_load_ps(f[7]);
      emb = _mm256_load_ps(f[8]);
      tMax = _mm256_load_si256(reinterpret_cast<const I*>(n[0]));
      shinV = _mm256_load_si256(reinterpret_cast<const I*>(n[1]));
    }
    const unsigned shin = unsigned(r0.material.shininess);
    const I x0 = offX(ax), x1 = offX(clampI(_mm256_add_epi32(ix, one), n1, nx));
    const I y0 = offY(ay), y1 = offY(clampI(_mm256_add_epi32(iy, one), n1, ny));
    const I z0 = offZ(az), z1 = offZ(clampI(_mm256_add_epi32(iz, one), n1, nz));
    const I y0z0 = _mm256_add_epi32(y0, z0), y1z0 = _mm256_add_epi32(y1, z0);
    const I y0z1 = _mm256_add_epi32(y0, z1), y1z1 = _mm256_add_epi32(y1, z1);
    const auto at = [&](I u, I v) __attribute__((always_inline)) { return gatherVoxel(base, _mm256_add_epi32(u, v)); };
    // Voxels (i, i + 1) of a row. With 16-bit voxels one 4-byte load reads both where voxel
    // i + 1 follows voxel i in memory (not across a brick border or the clamped volume edge);
    // only when some working lane is not so does the row take a second load, blended in there.
    const I adj = _mm256_cmpeq_epi32(_mm256_add_epi32(x0, one), x1);
    const bool allAdjacent = ((bits(asV(adj)) | ~work) & 0xFF) == 0xFF;
    const auto pair = [&](I yz, V& v0, V& v1) __attribute__((always_inline)) {
      if constexpr (sizeof(T) == 2) {
        const I p = gather32<T, 2>(base, _mm256_add_epi32(x0, yz));
        if constexpr (std::is_same_v<T, std::int16_t>) {
          v0 = _mm256_cvtepi32_ps(_mm256_srai_epi32(_mm256_slli_epi32(p, 16), 16));
          v1 = _mm256_cvtepi32_ps(_mm256_srai_epi32(p, 16));
        } else {
          v0 = _mm256_cvtepi32_ps(_mm256_and_si256(p, _mm256_set1_epi32(0xFFFF)));
          v1 = _mm256_cvtepi32_ps(_mm256_srli_epi32(p, 16));
        }
        if (!allAdjacent) v1 = sel(asV(adj), v1, at(x1, yz));
      } else {
        v0 = at(x0, yz);
        v1 = at(x1, yz);
      }
    };
    V c000, c100, c010, c110, c001, c101, c011, c111;
    // Gradient records where every working lane's cell has all its corners inside the grid
    // (0 <= i <= dims - 2 per axis): there the records hold exactly the differences below.
    const I m1 = _mm256_set1_epi32(-1);
    const I inner = _mm256_and_si256(
        _mm256_and_si256(_mm256_and_si256(_mm256_cmpgt_epi32(ix, m1), _mm256_cmpgt_epi32(nx, ix)),
                         _mm256_and_si256(_mm256_cmpgt_epi32(iy, m1), _mm256_cmpgt_epi32(ny, iy))),
        _mm256_and_si256(_mm256_cmpgt_epi32(iz, m1), _mm256_cmpgt_epi32(nz, iz)));
    const bool useRecords = o.records != nullptr && ((bits(asV(inner)) | ~work) & 0xFF) == 0xFF;
    I R[4][4];  // rows y0z0, y1z0, y0z1, y1z1 (recordRow())
    if (useRecords) {
      recordSamples += unsigned(std::popcount(unsigned(work)));
      recordRow(o.records, _mm256_add_epi32(x0, y0z0), _mm256_add_epi32(x1, y0z0), allAdjacent, R[0]);
      recordRow(o.records, _mm256_add_epi32(x0, y1z0), _mm256_add_epi32(x1, y1z0), allAdjacent, R[1]);
      recordRow(o.records, _mm256_add_epi32(x0, y0z1), _mm256_add_epi32(x1, y0z1), allAdjacent, R[2]);
      recordRow(o.records, _mm256_add_epi32(x0, y1z1), _mm256_add_epi32(x1, y1z1), allAdjacent, R[3]);
      const auto val = [&](I p) __attribute__((always_inline)) { return o.recordsUnsigned ? lo16u(p) : lo16(p); };
      c000 = val(R[0][0]);
      c100 = val(R[0][2]);
      c010 = val(R[1][0]);
      c110 = val(R[1][2]);
      c001 = val(R[2][0]);
      c101 = val(R[2][2]);
      c011 = val(R[3][0]);
      c111 = val(R[3][2]);
    } else {
      pair(y0z0, c000, c100);
      pair(y1z0, c010, c110);
      pair(y0z1, c001, c101);
      pair(y1z1, c011, c111);
    }
    // detail::value().
    const V c00 = lerp(c000, c100, fx), c10 = lerp(c010, c110, fx);
    const V c01 = lerp(c001, c101, fx), c11 = lerp(c011, c111, fx);
    const V stored = lerp(lerp(c00, c10, fy), lerp(c01, c11, fy), fz);
    // classifyShade(): physical value, TransferTable::lookup().
    const V value = add(mul(stored, slope), icpt);
    V x = mul(sub(value, tLo), tScale);
    x = _mm256_and_ps(_mm256_cmp_ps(x, zero, _CMP_GT_OQ), x);
    x = sel(_mm256_cmp_ps(x, tLast, _CMP_LT_OQ), x, tLast);
    const I ti = _mm256_min_epi32(_mm256_cvttps_epi32(x), tMax);
    const V tf = sub(x, _mm256_cvtepi32_ps(ti));
    // Entries ti and ti + 1 of every lane: one 32-byte load per lane, transposed.
    alignas(32) std::int32_t tis[8];
    _mm256_store_si256(reinterpret_cast<I*>(tis), ti);
    V e[8];
    for (int l = 0; l < 8; ++l) e[l] = _mm256_loadu_ps(tables[l] + 4 * tis[l]);
    transpose8(e);  // e[c]: component c of entry ti (c < 4) and of entry ti + 1 (c >= 4)
    const V alpha = lerp(e[3], e[7], tf);
    const int contrib = work & bits(_mm256_cmp_ps(alpha, zero, _CMP_GT_OQ));
    alphaOut = alpha;
    if (contrib) {
      r = lerp(e[0], e[4], tf);
      g = lerp(e[1], e[5], tf);
      b = lerp(e[2], e[6], tf);
      if (o.shading) {
        V gx, gy, gz;
        if (useRecords) {
          // The corners' voxel central differences, interpolated as below.
          const auto d = [&](int row, int ch) __attribute__((always_inline)) {
            return ch == 0 ? hi16(R[row][0]) : ch == 1 ? lo16(R[row][1]) : hi16(R[row][1]);
          };
          const auto d1 = [&](int row, int ch) __attribute__((always_inline)) {
            return ch == 0 ? hi16(R[row][2]) : ch == 1 ? lo16(R[row][3]) : hi16(R[row][3]);
          };
          const auto axis = [&](int ch) __attribute__((always_inline)) {
            const V e00 = lerp(d(0, ch), d1(0, ch), fx), e10 = lerp(d(1, ch), d1(1, ch), fx);
            const V e01 = lerp(d(2, ch), d1(2, ch), fx), e11 = lerp(d(3, ch), d1(3, ch), fx);
            return lerp(lerp(e00, e10, fy), lerp(e01, e11, fy), fz);
          };
          gx = axis(0);
          gy = axis(1);
          gz = axis(2);
        } else {
          // detail::gradient(): the 24 further voxels.
          const I xm = offX(clampI(_mm256_sub_epi32(ix, one), n1, nx));
          const I x2 = offX(clampI(_mm256_add_epi32(ix, two), n1, nx));
          const I ym = offY(clampI(_mm256_sub_epi32(iy, one), n1, ny));
          const I y2 = offY(clampI(_mm256_add_epi32(iy, two), n1, ny));
          const I zm = offZ(clampI(_mm256_sub_epi32(iz, one), n1, nz));
          const I z2 = offZ(clampI(_mm256_add_epi32(iz, two), n1, nz));
          const V dx00 = lerp(sub(c100, at(xm, y0z0)), sub(at(x2, y0z0), c000), fx);
          const V dx10 = lerp(sub(c110, at(xm, y1z0)), sub(at(x2, y1z0), c010), fx);
          const V dx01 = lerp(sub(c101, at(xm, y0z1)), sub(at(x2, y0z1), c001), fx);
          const V dx11 = lerp(sub(c111, at(xm, y1z1)), sub(at(x2, y1z1), c011), fx);
          gx = lerp(lerp(dx00, dx10, fy), lerp(dx01, dx11, fy), fz);
          // Rows one voxel off in y or z: (i, i + 1) pairs.
          V a0[8], a1[8];
          pair(_mm256_add_epi32(ym, z0), a0[0], a1[0]);
          pair(_mm256_add_epi32(y2, z0), a0[1], a1[1]);
          pair(_mm256_add_epi32(ym, z1), a0[2], a1[2]);
          pair(_mm256_add_epi32(y2, z1), a0[3], a1[3]);
          pair(_mm256_add_epi32(y0, zm), a0[4], a1[4]);
          pair(_mm256_add_epi32(y1, zm), a0[5], a1[5]);
          pair(_mm256_add_epi32(y0, z2), a0[6], a1[6]);
          pair(_mm256_add_epi32(y1, z2), a0[7], a1[7]);
          const V dy00 = lerp(sub(c010, a0[0]), sub(c110, a1[0]), fx);
          const V dy10 = lerp(sub(a0[1], c000), sub(a1[1], c100), fx);
          const V dy01 = lerp(sub(c011, a0[2]), sub(c111, a1[2]), fx);
          const V dy11 = lerp(sub(a0[3], c001), sub(a1[3], c101), fx);
          gy = lerp(lerp(dy00, dy10, fy), lerp(dy01, dy11, fy), fz);
          const V dz00 = lerp(sub(c001, a0[4]), sub(c101, a1[4]), fx);
          const V dz10 = lerp(sub(c011, a0[5]), sub(c111, a1[5]), fx);
          const V dz01 = lerp(sub(a0[6], c000), sub(a1[6], c100), fx);
          const V dz11 = lerp(sub(a0[7], c010), sub(a1[7], c110), fx);
          gz = lerp(lerp(dz00, dz10, fy), lerp(dz01, dz11, fy), fz);
        }
        // 0.5 * gradient * slope, then gradientToWorld (glm mat3 * vec3).
        const V half = set1(0.5f);
        const V hx = mul(mul(half, gx), slope), hy = mul(mul(half, gy), slope), hz = mul(mul(half, gz), slope);
        const V wx = add(add(mul(set1(M[0][0]), hx), mul(set1(M[1][0]), hy)), mul(set1(M[2][0]), hz));
        const V wy = add(add(mul(set1(M[0][1]), hx), mul(set1(M[1][1]), hy)), mul(set1(M[2][1]), hz));
        const V wz = add(add(mul(set1(M[0][2]), hx), mul(set1(M[1][2]), hy)), mul(set1(M[2][2]), hz));
        // detail::shadeInline().
        const V len = _mm256_sqrt_ps(dot3(wx, wy, wz, wx, wy, wz));
        const V cr = add(emr, mul(r, amb)), cg = add(emg, mul(g, amb)), cb = add(emb, mul(b, amb));
        const V lit = _mm256_cmp_ps(len, set1(1e-6f), _CMP_GT_OQ);
        V fr = cr, fg = cg, fb = cb;  // flat: fully lit diffuse, no highlight
        V sr = cr, sg = cg, sb = cb;  // oriented
                  const V inv = _mm256_div_ps(onef, len);
        V nxv = mul(wx, inv), nyv = mul(wy, inv), nzv = mul(wz, inv);
        V ndv = dot3(nxv, nyv, nzv, tvx, tvy, tvz);
        const V flip = _mm256_cmp_ps(ndv, zero, _CMP_LT_OQ);
        const V sign = _mm256_and_ps(flip, set1(-0.0f));
        nxv = _mm256_xor_ps(nxv, sign);
        nyv = _mm256_xor_ps(nyv, sign);
        nzv = _mm256_xor_ps(nzv, sign);
        ndv = _mm256_xor_ps(ndv, sign);
        ndv = _mm256_max_ps(ndv, zero);  // std::max(0, ndv): NaN -> 0
        for (const FrameLights::L& li : lights) {
          const V ir = set1(li.intensity.r), ig = set1(li.intensity.g), ib = set1(li.intensity.b);
          const V rd = mul(r, dif), gd = mul(g, dif), bd = mul(b, dif);
          fr = add(fr, mul(rd, ir));
          fg = add(fg, mul(gd, ig));
          fb = add(fb, mul(bd, ib));
          V ndl = ndv, ndh = ndv;
          if (!li.headlight) {
            const V lx = set1(li.toLight.x), ly = set1(li.toLight.y), lz = set1(li.toLight.z);
            ndl = _mm256_max_ps(dot3(nxv, nyv, nzv, lx, ly, lz), zero);
            V hxv = add(lx, tvx), hyv = add(ly, tvy), hzv = add(lz, tvz);
            const V is = _mm256_div_ps(onef, _mm256_sqrt_ps(dot3(hxv, hyv, hzv, hxv, hyv, hzv)));
            hxv = mul(hxv, is);
            hyv = mul(hyv, is);
            hzv = mul(hzv, is);
            ndh = _mm256_max_ps(dot3(nxv, nyv, nzv, hxv, hyv, hzv), zero);
          }
          // detail::specularPower() for an integer exponent, lane-wise.
          V pw = onef, pb = ndh;
          if (uniform) {
            V dead = zero;
            for (unsigned ex = shin;;) {
              if (ex & 1u) pw = mul(pw, pb);
              ex >>= 1u;
              if (ex == 0u) break;
              dead = _mm256_or_ps(dead, _mm256_cmp_ps(pb, set1(1e-18f), _CMP_LT_OQ));
              pb = _mm256_andnot_ps(dead, mul(pb, pb));
            }
            pw = _mm256_andnot_ps(dead, pw);
          } else {
            // Exponents differ per lane: a lane's result is fixed when its loop would return.
            I ev = shinV;
            V fin = zero, res = zero;
            while (true) {
              pw = sel(asV(_mm256_cmpeq_epi32(_mm256_and_si256(ev, one), one)), mul(pw, pb), pw);
              ev = _mm256_srli_epi32(ev, 1);
              const V endNow = _mm256_andnot_ps(fin, asV(_mm256_cmpeq_epi32(ev, n1)));
              res = sel(endNow, pw, res);
              fin = _mm256_or_ps(fin, endNow);
              if (bits(fin) == 0xFF) break;
              fin = _mm256_or_ps(fin, _mm256_cmp_ps(pb, set1(1e-18f), _CMP_LT_OQ));  // returns 0
              if (bits(fin) == 0xFF) break;
              pb = mul(pb, pb);
            }
            pw = res;
          }
          const V spec = _mm256_and_ps(_mm256_cmp_ps(ndh, zero, _CMP_GT_OQ), pw);
          const V dn = mul(dif, ndl), ss = mul(spc, spec);
          sr = add(sr, mul(add(mul(r, dn), ss), ir));
          sg = add(sg, mul(add(mul(g, dn), ss), ig));
          sb = add(sb, mul(add(mul(b, dn), ss), ib));
        }
        r = sel(lit, sr, fr);
        g = sel(lit, sg, fg);
        b = sel(lit, sb, fb);
      }
      }
    return contrib;
  }
};

template <class T>
void run(const PacketObject& o, const PacketRays& rays, const glm::ivec3& brick, const std::uint32_t* queue,
         std::size_t count, PacketCounters& counters, const PacketHooks& hooks) {
  const ObjectKernel<T> K(o);
  Lanes L;
  std::memset(&L, 0, sizeof(L));
  int active = 0;
  std::size_t next = 0;
  const auto fill = [&](int l) {
    while (next < count) {
      const std::uint32_t si = queue[next++];
      const MonoSeg& m = rays.segs[si];
      if (m.k > m.kEnd) continue;
      const ObjectRay& r = rays.objRays[std::size_t(m.pixel) * rays.stride + rays.object];
      L.ox[l] = r.origin.x;
      L.oy[l] = r.origin.y;
      L.oz[l] = r.origin.z;
      L.dx[l] = r.direction.x;
      L.dy[l] = r.direction.y;
      L.dz[l] = r.direction.z;
      L.start(l, rays, m.pixel, m.k, m.kEnd);
      L.seg[l] = si;
      active |= 1 << l;
      return;
    }
    // No segment left: park the lane on a harmless state (sample 0 of a zero ray: cell 0).
    L.ox[l] = L.oy[l] = L.oz[l] = L.dx[l] = L.dy[l] = L.dz[l] = 0.0f;
    L.k[l] = 0;
    L.kEnd[l] = -1;
  };
  const auto release = [&](int l) {
    glm::vec4& a = rays.acc[L.pixel[l]];
    a = glm::vec4(L.ar[l], L.ag[l], L.ab[l], L.aa[l]);
    active &= ~(1 << l);
  };
  for (int l = 0; l < 8; ++l) fill(l);

  const I n1 = _mm256_set1_epi32(0);
  const __m128i bshift = _mm_cvtsi32_si128(o.brickShift);
  const I bx = _mm256_set1_epi32(brick.x), by = _mm256_set1_epi32(brick.y), bz = _mm256_set1_epi32(brick.z);
  const __m256d step = _mm256_set1_pd(rays.stepMm);
  const V et = set1(rays.earlyTermination);
  const I ahead = _mm256_set1_epi32(kPrefetchSteps);
  const auto stepsAhead = [&](I k) __attribute__((always_inline)) { return sampleT(_mm256_add_epi32(k, ahead), step); };

  while (active) {
    ++counters.steps;
    const I k = _mm256_load_si256(reinterpret_cast<const I*>(L.k));
    const V t = sampleT(k, step);
    // samplePosition(): origin + direction * t.
    const V px = add(_mm256_load_ps(L.ox), mul(_mm256_load_ps(L.dx), t));
    const V py = add(_mm256_load_ps(L.oy), mul(_mm256_load_ps(L.dy), t));
    const V pz = add(_mm256_load_ps(L.oz), mul(_mm256_load_ps(L.dz), t));
    const typename ObjectKernel<T>::Pos q = K.position(px, py, pz);
    const I ax = q.ax, ay = q.ay, az = q.az;
    const I inB = _mm256_and_si256(
        _mm256_and_si256(_mm256_cmpeq_epi32(_mm256_sra_epi32(ax, bshift), bx),
                         _mm256_cmpeq_epi32(_mm256_sra_epi32(ay, bshift), by)),
        _mm256_cmpeq_epi32(_mm256_sra_epi32(az, bshift), bz));
    const int inBrick = bits(asV(inB)) & active;
    // Lanes whose segment left the brick: on to the next visible brick (place()).
    for (int left = active & ~inBrick; left; left &= left - 1) {
      const int l = std::countr_zero(unsigned(left));
      rays.segs[L.seg[l]].k = L.k[l];
      release(l);
      hooks.leave(hooks.ctx, L.seg[l]);
    }
    // Software prefetch of the voxels of every lane's sample kPrefetchSteps ahead: the brick's
    // rows are in L2 at best, and a step's loads depend on a long chain of arithmetic.
    K.prefetch(add(_mm256_load_ps(L.ox), mul(_mm256_load_ps(L.dx), stepsAhead(k))),
               add(_mm256_load_ps(L.oy), mul(_mm256_load_ps(L.dy), stepsAhead(k))),
               add(_mm256_load_ps(L.oz), mul(_mm256_load_ps(L.dz), stepsAhead(k))));
    const int work = K.leafVisible(q, inBrick);
    counters.leafSkipped += unsigned(std::popcount(unsigned(inBrick & ~work)));
    int term = 0;
    if (work) {
      counters.samples += unsigned(std::popcount(unsigned(work)));
      if (hooks.record)
        for (int w = work; w; w &= w - 1) {
          const int l = std::countr_zero(unsigned(w));
          hooks.record(hooks.ctx, L.pixel[l], L.k[l]);
        }
      V r, g, b, alpha;
      const int contrib = K.shade(q, work, _mm256_load_ps(L.tx), _mm256_load_ps(L.ty), _mm256_load_ps(L.tz), r, g,
                                  b, alpha);
      if (contrib) {
        L.composite(contrib, r, g, b, alpha);
        counters.shaded += unsigned(std::popcount(unsigned(contrib)));
        term = contrib & bits(_mm256_cmp_ps(_mm256_load_ps(L.aa), et, _CMP_GE_OQ));
        for (int d = term; d; d &= d - 1) {
          const int l = std::countr_zero(unsigned(d));
          rays.done[L.pixel[l]] = 1;
          ++counters.earlyTerminations;
          release(l);
          fill(l);
        }
      }
    }
    // Advance the lanes still in the brick; finished segments make room for queued ones.
    const int advance = inBrick & ~term;
    const I adv = _mm256_cmpgt_epi32(
        _mm256_and_si256(_mm256_set1_epi32(advance), _mm256_setr_epi32(1, 2, 4, 8, 16, 32, 64, 128)), n1);
    const I k1 = _mm256_sub_epi32(k, adv);  // adv lanes are -1
    _mm256_store_si256(reinterpret_cast<I*>(L.k), _mm256_blendv_epi8(
        _mm256_load_si256(reinterpret_cast<const I*>(L.k)), k1, adv));
    const int ended =
        advance & bits(asV(_mm256_cmpgt_epi32(k1, _mm256_load_si256(reinterpret_cast<const I*>(L.kEnd)))));
    for (int d = ended; d; d &= d - 1) {
      const int l = std::countr_zero(unsigned(d));
      rays.segs[L.seg[l]].k = L.k[l];
      release(l);
      fill(l);
    }
    for (int d = active ^ 0xFF, fresh = 0; d && next < count; d &= d - 1) {
      (void)fresh;
      fill(std::countr_zero(unsigned(d)));
    }
  }
  counters.recordSamples += K.recordSamples;
}

// One object's step of the multi kernel: positions from the lanes' rays for this object, leaf
// test, shading; returns the contributing lanes (worked: the lanes sampled).
struct MultiLanes {
  float ox[8][8], oy[8][8], oz[8][8], dx[8][8], dy[8][8], dz[8][8];  // [object][lane]
};
// One object's step of the multi kernel: positions from the lanes' rays for this object, leaf
// test, shading; returns the contributing lanes (worked: the lanes sampled). `kernel` is the
// object's ObjectKernel<T>, built once per multiPacket() call.
template <class T>
int multiObjectStep(const void* kernel, const MultiLanes& ml, int j, V t, int active, V tvx, V tvy, V tvz, V& r,
                    V& g, V& b, V& alpha, int& worked) {
  const ObjectKernel<T>& K = *static_cast<const ObjectKernel<T>*>(kernel);
  const V px = add(_mm256_load_ps(ml.ox[j]), mul(_mm256_load_ps(ml.dx[j]), t));
  const V py = add(_mm256_load_ps(ml.oy[j]), mul(_mm256_load_ps(ml.dy[j]), t));
  const V pz = add(_mm256_load_ps(ml.oz[j]), mul(_mm256_load_ps(ml.dz[j]), t));
  const typename ObjectKernel<T>::Pos q = K.position(px, py, pz);
  worked = K.leafVisible(q, active);
  if (!worked) return 0;
  return K.shade(q, worked, tvx, tvy, tvz, r, g, b, alpha);
}
using MultiStepFn = int (*)(const void*, const MultiLanes&, int, V, int, V, V, V, V&, V&, V&, V&, int&);
using AnyKernel = std::variant<std::monostate, ObjectKernel<std::uint8_t>, ObjectKernel<std::int16_t>,
                               ObjectKernel<std::uint16_t>, ObjectKernel<float>>;

}  // namespace

void multiPacket(const PacketObject* const* objects, const std::size_t* objectIndex, int objectCount,
                 const PacketRays& rays, const MultiSeg* segs, std::size_t count, PacketCounters* counters,
                 const PacketHooks& hooks) {
  AnyKernel kernels[8];
  const void* kernel[8];
  MultiStepFn fns[8];
  for (int j = 0; j < objectCount; ++j)
    visitVoxelType(objects[j]->type, [&](auto tag) {
      using T = decltype(tag);
      kernel[j] = &kernels[j].template emplace<ObjectKernel<T>>(*objects[j]);
      fns[j] = &multiObjectStep<T>;
    });
  Lanes L;
  MultiLanes ml;
  std::memset(&L, 0, sizeof(L));
  std::memset(&ml, 0, sizeof(ml));
  int active = 0;
  std::size_t next = 0;
  const auto fill = [&](int l) {
    if (next < count) {
      const MultiSeg& m = segs[next];
      L.seg[l] = std::uint32_t(next++);
      for (int j = 0; j < objectCount; ++j) {
        const ObjectRay& r = rays.objRays[std::size_t(m.pixel) * rays.stride + objectIndex[j]];
        ml.ox[j][l] = r.origin.x;
        ml.oy[j][l] = r.origin.y;
        ml.oz[j][l] = r.origin.z;
        ml.dx[j][l] = r.direction.x;
        ml.dy[j][l] = r.direction.y;
        ml.dz[j][l] = r.direction.z;
      }
      L.start(l, rays, m.pixel, m.kBegin, m.kEnd);
      active |= 1 << l;
      return;
    }
    for (int j = 0; j < objectCount; ++j) ml.ox[j][l] = ml.oy[j][l] = ml.oz[j][l] = ml.dx[j][l] = ml.dy[j][l] = ml.dz[j][l] = 0.0f;
    L.k[l] = 0;
    L.kEnd[l] = -1;
  };
  const auto release = [&](int l) {
    rays.acc[L.pixel[l]] = glm::vec4(L.ar[l], L.ag[l], L.ab[l], L.aa[l]);
    active &= ~(1 << l);
  };
  for (int l = 0; l < 8; ++l) fill(l);
  const I n1 = _mm256_setzero_si256();
  const I laneBits = _mm256_setr_epi32(1, 2, 4, 8, 16, 32, 64, 128);
  const __m256d step = _mm256_set1_pd(rays.stepMm);
  const V et = set1(rays.earlyTermination);
  while (active) {
    const I k = _mm256_load_si256(reinterpret_cast<const I*>(L.k));
    const V t = sampleT(k, step);
    const V tvx = _mm256_load_ps(L.tx), tvy = _mm256_load_ps(L.ty), tvz = _mm256_load_ps(L.tz);
    int any = 0;
    for (int j = 0; j < objectCount; ++j) {
      V r, g, b, alpha;
      int worked = 0;
      const int contrib = fns[j](kernel[j], ml, j, t, active, tvx, tvy, tvz, r, g, b, alpha, worked);
      counters[j].leafSkipped += unsigned(std::popcount(unsigned(active & ~worked)));
      counters[j].samples += unsigned(std::popcount(unsigned(worked)));
      if (hooks.recordObject)
        for (int w = worked; w; w &= w - 1) {
          const int l = std::countr_zero(unsigned(w));
          hooks.recordObject(hooks.ctx, L.pixel[l], objectIndex[j], L.k[l]);
        }
      if (!contrib) continue;
      any |= contrib;
      counters[j].shaded += unsigned(std::popcount(unsigned(contrib)));
      L.composite(contrib, r, g, b, alpha);
    }
    // Early ray termination after every object at the sample, on rays that got a contribution.
    const int term = any & bits(_mm256_cmp_ps(_mm256_load_ps(L.aa), et, _CMP_GE_OQ));
    for (int d = term; d; d &= d - 1) {
      const int l = std::countr_zero(unsigned(d));
      rays.done[L.pixel[l]] = 1;
      ++counters[0].earlyTerminations;
      release(l);
      fill(l);
    }
    const int advance = active & ~term;
    const I adv = _mm256_cmpgt_epi32(_mm256_and_si256(_mm256_set1_epi32(advance), laneBits), n1);
    const I k1 = _mm256_sub_epi32(_mm256_load_si256(reinterpret_cast<const I*>(L.k)), adv);
    _mm256_store_si256(reinterpret_cast<I*>(L.k), k1);
    const int ended = advance & bits(asV(_mm256_cmpgt_epi32(k1, _mm256_load_si256(reinterpret_cast<const I*>(L.kEnd)))));
    for (int d = ended; d; d &= d - 1) {
      const int l = std::countr_zero(unsigned(d));
      release(l);
      fill(l);
    }
  }
  for (int j = 0; j < objectCount; ++j)
    visitVoxelType(objects[j]->type, [&](auto tag) {
      counters[j].recordSamples += static_cast<const ObjectKernel<decltype(tag)>*>(kernel[j])->recordSamples;
    });
}

void monoPacketBrick(const PacketObject& o, const PacketRays& rays, const glm::ivec3& brick,
                     const std::uint32_t* queue, std::size_t count, PacketCounters& counters,
                     const PacketHooks& hooks) {
  visitVoxelType(o.type, [&](auto tag) { run<decltype(tag)>(o, rays, brick, queue, count, counters, hooks); });
}

}  // namespace vobj::render::detail

#pragma GCC pop_options
#else
namespace vobj::render::detail {
void monoPacketBrick(const PacketObject&, const PacketRays&, const glm::ivec3&, const std::uint32_t*, std::size_t,
                     PacketCounters&, const PacketHooks&) {}
void multiPacket(const PacketObject* const*, const std::size_t*, int, const PacketRays&, const MultiSeg*, std::size_t,
                 PacketCounters*, const PacketHooks&) {}
}  // namespace vobj::render::detail
#endif
