// The packet kernels of the segmented renderer (mono_packet.h), written once over Google Highway
// vectors and compiled for every Highway target by foreach_target.h: packet_kernel.cpp (the mono
// and multi kernels) and kernel_bound_packet.cpp (`vobj bench bound`) include this file once per
// target. A value of the kernels is U Highway vectors (U = 1 or 2): with two, each operation is
// issued for two independent halves back to back, so their dependency chains overlap.
//
// Every lane repeats the float operations of shading.h's sampleObject() / classifyShade() /
// shadeInline() / compositeOver() in the same order, with separate multiplies and adds (never
// MulAdd; the including files are compiled with -ffp-contract=off, so the compiler fuses nothing
// either), so every target gives the scalar kernel's bits.
//
// Per-target include guard: Highway's convention for code compiled once per target.
#if defined(VOBJ_RENDER_PACKET_KERNEL_INL_H_) == defined(HWY_TARGET_TOGGLE)
#ifdef VOBJ_RENDER_PACKET_KERNEL_INL_H_
#undef VOBJ_RENDER_PACKET_KERNEL_INL_H_
#else
#define VOBJ_RENDER_PACKET_KERNEL_INL_H_
#endif

#include <bit>
#include <cstdint>
#include <cstring>
#include <type_traits>
#include <utility>
#include <variant>

#include "hwy/cache_control.h"
#include "hwy/highway.h"
#include "kernels/mono_packet.h"

// HWY_SCALAR (one lane, Highway's fallback where GCC's EMU128 is broken) has no kernels: the
// scalar kernel of shading.h is the fallback (packet_kernel.cpp never chooses it).
#if HWY_TARGET != HWY_SCALAR
HWY_BEFORE_NAMESPACE();
namespace vobj::render::detail::HWY_NAMESPACE {
namespace hn = hwy::HWY_NAMESPACE;

#define VOBJ_AI __attribute__((always_inline))

// ---------------------------------------------------------------------------------------------
// Lane values: U full Highway vectors. The operations are named after what the kernels need and
// map one to one onto Highway operations of each vector.

using DF = hn::ScalableTag<float>;
using DI = hn::RebindToSigned<DF>;
using VecF = hn::Vec<DF>;
using VecI = hn::Vec<DI>;
using MaskF = hn::Mask<DF>;
constexpr int kV = int(hn::MaxLanes(DF()));  // lanes of one vector
static_assert(kV >= 4 && kV <= 16, "lane masks are 32-bit words of at most two vectors");

template <int U>
struct V {
  VecF v[U];
};
template <int U>
struct I {
  VecI v[U];
};
template <int U>
struct VM {
  MaskF v[U];
};

// R{ f(0), ..., f(U - 1) } with the vector index a compile-time constant.
template <class R, int U, class F>
VOBJ_AI inline R each(F&& f) {
  return [&]<int... k>(std::integer_sequence<int, k...>) VOBJ_AI {
    return R{{f(std::integral_constant<int, k>())...}};
  }
  (std::make_integer_sequence<int, U>());
}
#define VOBJ_F1(name, expr)                    \
  template <int U>                             \
  VOBJ_AI inline V<U> name(V<U> a) {           \
    return each<V<U>, U>([&](auto k) VOBJ_AI { \
      const VecF x = a.v[k];                   \
      return expr;                             \
    });                                        \
  }
#define VOBJ_F2(R, name, A, B, expr)           \
  template <int U>                             \
  VOBJ_AI inline R<U> name(A<U> a, B<U> b) {   \
    return each<R<U>, U>([&](auto k) VOBJ_AI { \
      const auto x = a.v[k];                   \
      const auto y = b.v[k];                   \
      return expr;                             \
    });                                        \
  }
VOBJ_F2(V, add, V, V, hn::Add(x, y))
VOBJ_F2(V, sub, V, V, hn::Sub(x, y))
VOBJ_F2(V, mul, V, V, hn::Mul(x, y))
VOBJ_F2(V, div, V, V, hn::Div(x, y))
VOBJ_F2(V, maxV, V, V, hn::Max(x, y))  // x86: maxps(x, y), y where either is NaN, as std::max(y, x)
VOBJ_F1(sqrtV, hn::Sqrt(x))
VOBJ_F2(VM, cmpgt, V, V, hn::Gt(x, y))
VOBJ_F2(VM, cmplt, V, V, hn::Lt(x, y))
VOBJ_F2(VM, cmpge, V, V, hn::Ge(x, y))
VOBJ_F2(VM, cmpnlt, V, V, hn::Not(hn::Lt(x, y)))  // !(x < y): true where either is NaN
VOBJ_F2(VM, mor, VM, VM, hn::Or(x, y))
VOBJ_F2(VM, mand, VM, VM, hn::And(x, y))
VOBJ_F2(VM, mandnot, VM, VM, hn::AndNot(x, y))           // ~x & y
VOBJ_F2(V, zeroUnless, VM, V, hn::IfThenElseZero(x, y))  // x ? y : 0
VOBJ_F2(V, negIf, VM, V, hn::IfThenElse(x, hn::Neg(y), y))
VOBJ_F2(I, iadd, I, I, hn::Add(x, y))
VOBJ_F2(I, isub, I, I, hn::Sub(x, y))
VOBJ_F2(I, imul, I, I, hn::Mul(x, y))
VOBJ_F2(I, imin, I, I, hn::Min(x, y))
VOBJ_F2(I, imax, I, I, hn::Max(x, y))
VOBJ_F2(I, iand, I, I, hn::And(x, y))
VOBJ_F2(VM, icmpeq, I, I, hn::RebindMask(DF(), hn::Eq(x, y)))
VOBJ_F2(VM, icmpgt, I, I, hn::RebindMask(DF(), hn::Gt(x, y)))
#undef VOBJ_F1
#undef VOBJ_F2

template <int U>
VOBJ_AI inline V<U> sel(VM<U> m, V<U> a, V<U> b) {  // m ? a : b
  return each<V<U>, U>([&](auto k) VOBJ_AI { return hn::IfThenElse(m.v[k], a.v[k], b.v[k]); });
}
template <int U>
VOBJ_AI inline I<U> isel(VM<U> m, I<U> a, I<U> b) {
  return each<I<U>, U>([&](auto k)
                           VOBJ_AI { return hn::IfThenElse(hn::RebindMask(DI(), m.v[k]), a.v[k], b.v[k]); });
}
template <int U>
VOBJ_AI inline V<U> set1(float x) {
  return each<V<U>, U>([&](auto) VOBJ_AI { return hn::Set(DF(), x); });
}
template <int U>
VOBJ_AI inline I<U> set1i(std::int32_t x) {
  return each<I<U>, U>([&](auto) VOBJ_AI { return hn::Set(DI(), x); });
}
template <int U>
VOBJ_AI inline V<U> loadV(const float* p) {
  return each<V<U>, U>([&](auto k) VOBJ_AI { return hn::Load(DF(), p + kV * k); });
}
template <int U>
VOBJ_AI inline void storeV(float* p, V<U> a) {
  for (int k = 0; k < U; ++k) hn::Store(a.v[k], DF(), p + kV * k);
}
template <int U>
VOBJ_AI inline I<U> loadI(const std::int32_t* p) {
  return each<I<U>, U>([&](auto k) VOBJ_AI { return hn::Load(DI(), p + kV * k); });
}
template <int U>
VOBJ_AI inline void storeI(std::int32_t* p, I<U> a) {
  for (int k = 0; k < U; ++k) hn::Store(a.v[k], DI(), p + kV * k);
}
template <int U>
VOBJ_AI inline V<U> asFloat(I<U> a) {
  return each<V<U>, U>([&](auto k) VOBJ_AI { return hn::BitCast(DF(), a.v[k]); });
}
// float -> int32 rounding toward zero, as the scalar kernel's int(x). On x86 the bare cvttps2dq,
// the instruction int(x) compiles to: the same INT_MIN out of range (where Highway's ConvertTo
// saturates), and three instructions fewer per conversion.
VOBJ_AI inline VecI truncate(VecF x) {
#if HWY_TARGET <= HWY_AVX3
  return VecI{_mm512_cvttps_epi32(x.raw)};
#elif HWY_TARGET == HWY_AVX2
  return VecI{_mm256_cvttps_epi32(x.raw)};
#elif HWY_TARGET == HWY_SSE4 || HWY_TARGET == HWY_SSSE3
  return VecI{_mm_cvttps_epi32(x.raw)};
#else
  return hn::ConvertTo(DI(), x);
#endif
}
template <int U>
VOBJ_AI inline I<U> cvtt(V<U> a) {
  return each<I<U>, U>([&](auto k) VOBJ_AI { return truncate(a.v[k]); });
}
template <int U>
VOBJ_AI inline V<U> cvt(I<U> a) {
  return each<V<U>, U>([&](auto k) VOBJ_AI { return hn::ConvertTo(DF(), a.v[k]); });
}
template <int U>
VOBJ_AI inline I<U> sraV(I<U> a, int s) {
  return each<I<U>, U>([&](auto k) VOBJ_AI { return hn::ShiftRightSame(a.v[k], s); });
}
template <int U>
VOBJ_AI inline I<U> sllV(I<U> a, int s) {
  return each<I<U>, U>([&](auto k) VOBJ_AI { return hn::ShiftLeftSame(a.v[k], s); });
}
template <int S, int U>
VOBJ_AI inline I<U> srai(I<U> a) {
  return each<I<U>, U>([&](auto k) VOBJ_AI { return hn::ShiftRight<S>(a.v[k]); });
}
template <int S, int U>
VOBJ_AI inline I<U> slli(I<U> a) {
  return each<I<U>, U>([&](auto k) VOBJ_AI { return hn::ShiftLeft<S>(a.v[k]); });
}
template <int S, int U>
VOBJ_AI inline I<U> srli(I<U> a) {
  const hn::RebindToUnsigned<DI> du;
  return each<I<U>, U>([&](auto k)
                           VOBJ_AI { return hn::BitCast(DI(), hn::ShiftRight<S>(hn::BitCast(du, a.v[k]))); });
}

// Lane masks as bit words: lane l of vector k is bit kV * k + l. The bytes go through memory as
// wide as StoreMaskBits() writes and LoadMaskBits() reads them, so the store forwards to the load.
using MaskWord = std::conditional_t<(kV > 8), std::uint16_t, std::uint8_t>;
template <int U>
VOBJ_AI inline unsigned bits(VM<U> m) {
  unsigned r = 0;
  for (int k = 0; k < U; ++k) {
    MaskWord w;
    hn::StoreMaskBits(DF(), m.v[k], reinterpret_cast<std::uint8_t*>(&w));
    r |= unsigned(w) << (kV * k);
  }
  return r;
}
template <int U>
VOBJ_AI inline VM<U> fromBits(unsigned b) {
  return each<VM<U>, U>([&](auto k) VOBJ_AI {
    const MaskWord w = MaskWord(b >> (kV * k));
    return hn::LoadMaskBits(DF(), reinterpret_cast<const std::uint8_t*>(&w));
  });
}

// samplePosition()'s t = float(double(k) * step), in double as sampleT() computes it.
template <int U>
VOBJ_AI inline V<U> sampleT(I<U> k, double stepMm) {
  const hn::Repartition<double, DF> dd;
  const hn::Half<DI> dih;
  const hn::Half<DF> dfh;
  const auto step = hn::Set(dd, stepMm);
  return each<V<U>, U>([&](auto j) VOBJ_AI {
    const auto lo = hn::Mul(hn::PromoteTo(dd, hn::LowerHalf(dih, k.v[j])), step);
    const auto hi = hn::Mul(hn::PromoteTo(dd, hn::UpperHalf(dih, k.v[j])), step);
    return hn::Combine(DF(), hn::DemoteTo(dfh, hi), hn::DemoteTo(dfh, lo));
  });
}

// 32-bit loads at byte offsets `Scale * idx` from base (the storage is padded for them,
// BrickedVolume::offX32()). AVX-512: hardware gathers (one vpgatherdd per 16 loads, about as
// fast as 16 scalar loads and inserts, 30 fewer instructions). AVX2 and SSE4: scalar loads
// inserted into the vector (on the AMD cores this was measured on, vpgatherdd ymm costs about
// 4.3 ns against 2 ns for 8 loads and inserts; storing the loads and loading them as a vector
// instead stalls on store forwarding). Elsewhere through memory.
#if HWY_TARGET == HWY_AVX2 || HWY_TARGET == HWY_SSE4
template <int Scale>
VOBJ_AI inline __m128i gather4(const char* b, __m128i idx) {
  const auto ld = [b](std::int32_t i) VOBJ_AI {
    std::int32_t v;
    std::memcpy(&v, b + std::ptrdiff_t(i) * Scale, 4);
    return v;
  };
  const long long q0 = _mm_cvtsi128_si64(idx), q1 = _mm_extract_epi64(idx, 1);
  __m128i r = _mm_cvtsi32_si128(ld(std::int32_t(q0)));
  r = _mm_insert_epi32(r, ld(std::int32_t(q0 >> 32)), 1);
  r = _mm_insert_epi32(r, ld(std::int32_t(q1)), 2);
  return _mm_insert_epi32(r, ld(std::int32_t(q1 >> 32)), 3);
}
#endif
template <int Scale, int U>
VOBJ_AI inline I<U> gather32(const void* base, I<U> idx) {
#if HWY_TARGET <= HWY_AVX3
  const std::int32_t* b = static_cast<const std::int32_t*>(base);
  return each<I<U>, U>([&](auto k) VOBJ_AI {
    const VecI off = Scale == 1 ? idx.v[k] : hn::ShiftLeft<std::countr_zero(unsigned(Scale))>(idx.v[k]);
    return hn::GatherOffset(DI(), b, off);
  });
#elif HWY_TARGET == HWY_AVX2
  const char* b = static_cast<const char*>(base);
  return each<I<U>, U>([&](auto k) VOBJ_AI {
    const __m256i i = idx.v[k].raw;
    return VecI{_mm256_set_m128i(gather4<Scale>(b, _mm256_extracti128_si256(i, 1)),
                                 gather4<Scale>(b, _mm256_castsi256_si128(i)))};
  });
#elif HWY_TARGET == HWY_SSE4
  const char* b = static_cast<const char*>(base);
  return each<I<U>, U>([&](auto k) VOBJ_AI { return VecI{gather4<Scale>(b, idx.v[k].raw)}; });
#else
  const char* b = static_cast<const char*>(base);
  alignas(64) std::int32_t ii[U * kV], v[U * kV];
  storeI(ii, idx);
  for (int l = 0; l < U * kV; ++l) std::memcpy(&v[l], b + std::ptrdiff_t(ii[l]) * Scale, 4);
  return loadI<U>(v);
#endif
}

// Transfer-table entries ti and ti + 1 of every lane (4 floats each, 32 contiguous bytes):
// e[c] is component c of entry ti (c < 4) and of ti + 1 (c >= 4). With 8 or more lanes per
// vector, one 32-byte load per lane and an 8x8 transpose per group of 8 lanes.
template <int U>
VOBJ_AI inline void tableEntries(const float* const* tables, I<U> ti, V<U>* e) {
  constexpr int N = U * kV;
  alignas(64) std::int32_t tis[N];
  storeI(tis, ti);
  if constexpr (kV >= 8) {
    const hn::FixedTag<float, (U > 0 ? 8 : 1)> d8;  // dependent: only targets with 8 lanes name it
    const hn::Repartition<double, decltype(d8)> d64;
    using V8 = hn::Vec<decltype(d8)>;
    constexpr int G = kV / 8;  // groups per vector
    V8 g[U][G][8];
    for (int k = 0; k < U; ++k)
      for (int q = 0; q < G; ++q) {
        V8* r = g[k][q];
        const int l0 = kV * k + 8 * q;
        for (int l = 0; l < 8; ++l) r[l] = hn::LoadU(d8, tables[l0 + l] + 4 * tis[l0 + l]);
        // 8x8 transpose: afterwards r[c][l] is the former r[l][c].
        const auto lo64 = [&](V8 a, V8 b) VOBJ_AI {
          return hn::BitCast(d8, hn::InterleaveLower(d64, hn::BitCast(d64, a), hn::BitCast(d64, b)));
        };
        const auto hi64 = [&](V8 a, V8 b) VOBJ_AI {
          return hn::BitCast(d8, hn::InterleaveUpper(d64, hn::BitCast(d64, a), hn::BitCast(d64, b)));
        };
        const V8 t0 = hn::InterleaveLower(d8, r[0], r[1]), t1 = hn::InterleaveUpper(d8, r[0], r[1]);
        const V8 t2 = hn::InterleaveLower(d8, r[2], r[3]), t3 = hn::InterleaveUpper(d8, r[2], r[3]);
        const V8 t4 = hn::InterleaveLower(d8, r[4], r[5]), t5 = hn::InterleaveUpper(d8, r[4], r[5]);
        const V8 t6 = hn::InterleaveLower(d8, r[6], r[7]), t7 = hn::InterleaveUpper(d8, r[6], r[7]);
        const V8 u0 = lo64(t0, t2), u1 = hi64(t0, t2), u2 = lo64(t1, t3), u3 = hi64(t1, t3);
        const V8 u4 = lo64(t4, t6), u5 = hi64(t4, t6), u6 = lo64(t5, t7), u7 = hi64(t5, t7);
        r[0] = hn::ConcatLowerLower(d8, u4, u0);
        r[1] = hn::ConcatLowerLower(d8, u5, u1);
        r[2] = hn::ConcatLowerLower(d8, u6, u2);
        r[3] = hn::ConcatLowerLower(d8, u7, u3);
        r[4] = hn::ConcatUpperUpper(d8, u4, u0);
        r[5] = hn::ConcatUpperUpper(d8, u5, u1);
        r[6] = hn::ConcatUpperUpper(d8, u6, u2);
        r[7] = hn::ConcatUpperUpper(d8, u7, u3);
      }
    for (int c = 0; c < 8; ++c)
      e[c] = each<V<U>, U>([&](auto k) VOBJ_AI {
        if constexpr (G == 1)
          return g[k][0][c];
        else
          return hn::Combine(DF(), g[k][1][c], g[k][0][c]);
      });
  } else {
    alignas(64) float t[8][N];
    for (int l = 0; l < N; ++l)
      for (int c = 0; c < 8; ++c) t[c][l] = tables[l][4 * tis[l] + c];
    for (int c = 0; c < 8; ++c) e[c] = loadV<U>(t[c]);
  }
}

// One row of a cell's corner records (GradientRecords: v, Dx, Dy, Dz as int16 per voxel) for
// every lane: the records of voxels x0 and x1 at addresses a0 and a1 (x1 = x0 + 1 in memory for
// every lane when `adjacent`: one 16-byte load per lane). Out: P[0] = (v, Dx) of x0, P[1] =
// (Dy, Dz) of x0, P[2], P[3] the same of x1; in each, the lower half holds the first channel of
// the vector's lanes as int16, the upper half the second.
using D16 = hn::Repartition<std::int16_t, DI>;
template <int U>
struct Rec {
  hn::Vec<D16> v[U];
};
template <int U>
VOBJ_AI inline void recordRow(const std::int16_t* rec, I<U> a0, I<U> a1, bool adjacent, Rec<U>* P) {
  constexpr int N = U * kV;
  // Dependent on U, so that only the branch of this target's block count below is compiled.
  using D16u = typename std::conditional<(U > 0), D16, void>::type;
  const hn::Full128<std::int16_t> d128;
  const hn::Half<decltype(d128)> d64;
  using Q = hn::Vec<decltype(d128)>;
  alignas(64) std::int32_t i0[N], i1[N];
  storeI(i0, a0);
  const auto at = [rec](std::int32_t a) VOBJ_AI { return rec + 4 * std::ptrdiff_t(a); };
  Q q[N];
  if (adjacent) {
    for (int l = 0; l < N; ++l) q[l] = hn::LoadU(d128, at(i0[l]));
  } else {
    storeI(i1, a1);
    for (int l = 0; l < N; ++l)
      q[l] = hn::Combine(d128, hn::LoadU(d64, at(i1[l])), hn::LoadU(d64, at(i0[l])));
  }
  const D16u d16;
  const hn::Repartition<std::int32_t, D16u> d32;
  const hn::Repartition<std::int64_t, D16u> d64x;
  constexpr int kBlocks = kV / 4;  // 128-bit blocks per vector: one lane's two records each
  // The 64-bit lane order that puts the first channel of every lane in the lower half.
  alignas(64) std::int64_t order[8] = {};
  for (int i = 0; i < 2 * kBlocks; ++i) order[i] = i < kBlocks ? 2 * i : 2 * (i - kBlocks) + 1;
  for (int k = 0; k < U; ++k) {
    const Q* qk = q + kV * k;
    // y[l]: in block b, the records of lane 4b + l.
    hn::Vec<D16> y[4];
    for (int l = 0; l < 4; ++l) {
      if constexpr (kBlocks == 1) {
        y[l] = qk[l];
      } else if constexpr (kBlocks == 2) {
        y[l] = hn::Combine(d16, qk[l + 4], qk[l]);
      } else {
        const hn::Half<D16u> d256;
        y[l] =
            hn::Combine(d16, hn::Combine(d256, qk[l + 12], qk[l + 8]), hn::Combine(d256, qk[l + 4], qk[l]));
      }
    }
    const auto A = hn::InterleaveLower(d16, y[0], y[1]), B = hn::InterleaveUpper(d16, y[0], y[1]);
    const auto C = hn::InterleaveLower(d16, y[2], y[3]), D = hn::InterleaveUpper(d16, y[2], y[3]);
    // Block b of a 32-bit interleave: (first channel, second channel) of lanes 4b .. 4b + 3.
    const auto lo32 = [&](hn::Vec<D16> a, hn::Vec<D16> b) VOBJ_AI {
      return hn::BitCast(d64x, hn::InterleaveLower(d32, hn::BitCast(d32, a), hn::BitCast(d32, b)));
    };
    const auto hi32 = [&](hn::Vec<D16> a, hn::Vec<D16> b) VOBJ_AI {
      return hn::BitCast(d64x, hn::InterleaveUpper(d32, hn::BitCast(d32, a), hn::BitCast(d32, b)));
    };
    const auto sort = [&](hn::Vec<decltype(d64x)> v) VOBJ_AI {
      if constexpr (kBlocks == 1)
        return hn::BitCast(d16, v);
      else
        return hn::BitCast(d16, hn::TableLookupLanes(v, hn::SetTableIndices(d64x, order)));
    };
    P[0].v[k] = sort(lo32(A, C));
    P[1].v[k] = sort(hi32(A, C));
    P[2].v[k] = sort(lo32(B, D));
    P[3].v[k] = sort(hi32(B, D));
  }
}
// The lower (first channel) or upper (second channel) int16 half of a record vector as floats.
template <int U>
VOBJ_AI inline V<U> lo16(const Rec<U>& p) {
  const hn::Half<D16> dh;
  return each<V<U>, U>(
      [&](auto k) VOBJ_AI { return hn::ConvertTo(DF(), hn::PromoteTo(DI(), hn::LowerHalf(dh, p.v[k]))); });
}
template <int U>
VOBJ_AI inline V<U> lo16u(const Rec<U>& p) {
  const hn::Half<hn::RebindToUnsigned<D16>> dh;
  const hn::RebindToUnsigned<DI> du;
  return each<V<U>, U>([&](auto k) VOBJ_AI {
    const auto w = hn::PromoteTo(du, hn::LowerHalf(dh, hn::BitCast(hn::RebindToUnsigned<D16>(), p.v[k])));
    return hn::ConvertTo(DF(), hn::BitCast(DI(), w));
  });
}
template <int U>
VOBJ_AI inline V<U> hi16(const Rec<U>& p) {
  const hn::Half<D16> dh;
  return each<V<U>, U>(
      [&](auto k) VOBJ_AI { return hn::ConvertTo(DF(), hn::PromoteTo(DI(), hn::UpperHalf(dh, p.v[k]))); });
}

// ---------------------------------------------------------------------------------------------
// The kernels' float arithmetic, in the scalar kernels' order (reconstruction.h, shading.h).

// prefetch(): how many steps ahead of a lane's sample its voxels are prefetched (6: the fastest
// of 1, 2, 3, 4, 6, 10 in `vobj bench layout`).
constexpr int kPrefetchSteps = 6;

template <int U>
VOBJ_AI inline I<U> clampI(I<U> v, I<U> lo, I<U> hi) {
  return imin(imax(v, lo), hi);
}
// reconstruction.h's lerp(): a + (b - a) * f.
template <int U>
VOBJ_AI inline V<U> lerp(V<U> a, V<U> b, V<U> f) {
  return add(a, mul(sub(b, a), f));
}
// (a.x*b.x + a.y*b.y) + a.z*b.z, glm::dot's order.
template <int U>
VOBJ_AI inline V<U> dot3(V<U> ax, V<U> ay, V<U> az, V<U> bx, V<U> by, V<U> bz) {
  return add(add(mul(ax, bx), mul(ay, by)), mul(az, bz));
}
// detail::floorF(): float(int(x)), minus one where that exceeds x.
template <int U>
VOBJ_AI inline V<U> floorV(V<U> x) {
  const V<U> t = cvt(cvtt(x));
  return sel(cmpgt(t, x), sub(t, set1<U>(1.0f)), t);
}

// N loads of exactly one E each (sign- or zero-extended to 32 bits): for storage without
// padding (label volumes).
template <class E, int U>
VOBJ_AI inline I<U> gatherExact(const void* base, I<U> idx) {
  constexpr int N = U * kV;
  const E* b = static_cast<const E*>(base);
  alignas(64) std::int32_t ii[N], v[N];
  storeI(ii, idx);
  for (int l = 0; l < N; ++l) {
    if constexpr (std::is_same_v<E, float>)
      v[l] = std::bit_cast<std::int32_t>(b[ii[l]]);
    else
      v[l] = std::int32_t(b[ii[l]]);
  }
  return loadI<U>(v);
}

template <class T, int U>
VOBJ_AI inline V<U> gatherVoxel(const T* base, I<U> addr) {
  const I<U> raw = gather32<int(sizeof(T))>(base, addr);  // 4-byte loads (BrickedVolume::offX32() padding)
  if constexpr (std::is_same_v<T, float>) {
    return asFloat(raw);
  } else if constexpr (std::is_same_v<T, std::int16_t>) {
    return cvt(srai<16>(slli<16>(raw)));
  } else if constexpr (std::is_same_v<T, std::uint16_t>) {
    return cvt(iand(raw, set1i<U>(0xFFFF)));
  } else {
    return cvt(iand(raw, set1i<U>(0xFF)));
  }
}

// One axis of BrickedVolume::address(): (i >> s) * stride + ((i & (B - 1)) << local).
template <int U>
struct AxisOffset {
  int s = 0, local = 0;
  I<U> mask, stride;
  VOBJ_AI I<U> operator()(I<U> i) const { return iadd(imul(sraV(i, s), stride), sllV(iand(i, mask), local)); }
};

// f(l) for every lane l of `mask`, lowest first.
template <class F>
VOBJ_AI inline void forEachLane(unsigned mask, F&& f) {
  for (; mask; mask &= mask - 1) f(std::countr_zero(mask));
}

// Lane state, one segment per lane.
template <int U>
struct alignas(64) Lanes {
  static constexpr int N = U * kV;
  float ox[N], oy[N], oz[N], dx[N], dy[N], dz[N];
  float ar[N], ag[N], ab[N], aa[N];
  float tx[N], ty[N], tz[N];
  std::int32_t k[N], kEnd[N];
  std::uint32_t seg[N], pixel[N];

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
  // No segment left for lane l: an empty sample range.
  void park(int l) {
    k[l] = 0;
    kEnd[l] = -1;
  }
  // Lane l's segment is done: its colour goes back to its pixel.
  void finish(int l, const PacketRays& rays) const {
    rays.acc[pixel[l]] = glm::vec4(ar[l], ag[l], ab[l], aa[l]);
  }
  // Eq. 1 for the lanes in `contrib`: acc += (1 - acc.a) * (rgb * alpha, alpha) (compositeOver()).
  VOBJ_AI void composite(unsigned contrib, V<U> r, V<U> g, V<U> b, V<U> alpha) {
    const VM<U> cm = fromBits<U>(contrib);
    const V<U> a0 = loadV<U>(aa);
    const V<U> w = sub(set1<U>(1.0f), a0);
    storeV(ar, sel(cm, add(loadV<U>(ar), mul(w, mul(r, alpha))), loadV<U>(ar)));
    storeV(ag, sel(cm, add(loadV<U>(ag), mul(w, mul(g, alpha))), loadV<U>(ag)));
    storeV(ab, sel(cm, add(loadV<U>(ab), mul(w, mul(b, alpha))), loadV<U>(ab)));
    storeV(aa, sel(cm, add(a0, mul(w, alpha)), a0));
  }
  // Moves the lanes of `mask` to their next sample; returns those past their segment's end.
  VOBJ_AI unsigned advance(unsigned mask) {
    const I<U> k0 = loadI<U>(k);
    const I<U> k1 = isel(fromBits<U>(mask), iadd(k0, set1i<U>(1)), k0);
    storeI(k, k1);
    return mask & bits(icmpgt(k1, loadI<U>(kEnd)));
  }
  // Sample positions at t of every lane: samplePosition()'s origin + direction * t.
  VOBJ_AI void position(V<U> t, V<U>& px, V<U>& py, V<U>& pz) const {
    px = add(loadV<U>(ox), mul(loadV<U>(dx), t));
    py = add(loadV<U>(oy), mul(loadV<U>(dy), t));
    pz = add(loadV<U>(oz), mul(loadV<U>(dz), t));
  }
};

// ---------------------------------------------------------------------------------------------
// One object's constants and the evaluation of N lanes' samples of it, in the stages of
// sampleObject(): reconstruction (cell, value), classification (region, transfer table),
// gradient, lighting (Blinn-Phong).
template <int U, class T>
struct ObjectKernel {
  static constexpr int N = U * kV;
  static constexpr unsigned kAll = N == 32 ? ~0u : (1u << N) - 1u;
  using Vf = V<U>;
  using Vi = I<U>;
  using Vm = VM<U>;

  // A sample's cell: floors, limited and clamped indices of positions p (detail::axis()).
  struct Pos {
    Vf px, py, pz, flx, fly, flz;
    Vi ix, iy, iz, ax, ay, az;
  };
  // Region of the lanes: transfer table and material as lane vectors.
  struct Region {
    bool uniform = true;     // every working lane has the region of the first one
    unsigned shininess = 0;  // the first working lane's, for uniform regions
    Vi shinV;                // per lane, otherwise
    Vf tLo, tScale, tLast, amb, dif, spc, emr, emg, emb;
    Vi tMax;
    const float* tables[N];
  };
  // The cell's corner addresses and values, and the gradient records when read.
  struct Cell {
    Vf fx, fy, fz;
    Vi x0, x1, y0, y1, z0, z1, y0z0, y1z0, y0z1, y1z1;
    Vm adj;            // x1 follows x0 in memory
    bool allAdjacent;  // for every working lane
    bool records;      // values (and gradients) from the gradient records
    Rec<U> R[4][4];    // rows y0z0, y1z0, y0z1, y1z1 (recordRow()), when `records`
    Vf c000, c100, c010, c110, c001, c101, c011, c111;
  };

  const PacketObject& o;
  const T* base;
  Vi n1, nx, ny, nz, loX, hiX, hiY, hiZ, one, two, bmask, lnx, lny, lmx, lmy, lmz, lsy, lsz;
  AxisOffset<U> offX, offY, offZ;
  Vf zero, onef, slope, icpt;
  std::ptrdiff_t rowOffset[12] = {};        // prefetch(): byte offsets of the rows from a cell's first voxel
  mutable std::uint64_t recordSamples = 0;  // samples reconstructed from the records

  explicit ObjectKernel(const PacketObject& obj) : o(obj), base(static_cast<const T*>(obj.voxels)) {
    n1 = set1i<U>(0);
    nx = set1i<U>(o.dims.x - 1);
    ny = set1i<U>(o.dims.y - 1);
    nz = set1i<U>(o.dims.z - 1);
    loX = set1i<U>(-2);
    hiX = set1i<U>(o.dims.x + 1);
    hiY = set1i<U>(o.dims.y + 1);
    hiZ = set1i<U>(o.dims.z + 1);
    one = set1i<U>(1);
    two = set1i<U>(2);
    bmask = set1i<U>((1 << o.brickShift) - 1);
    offX = {o.brickShift, 0, bmask, set1i<U>(o.brickStride.x)};
    offY = {o.brickShift, o.brickShift, bmask, set1i<U>(o.brickStride.y)};
    offZ = {o.brickShift, 2 * o.brickShift, bmask, set1i<U>(o.brickStride.z)};
    lnx = set1i<U>(o.leafNodes.x);
    lny = set1i<U>(o.leafNodes.y);
    // Label volume: nearest voxel of p (LabelAccessor::at()).
    lmx = set1i<U>(o.labels.dims.x - 1);
    lmy = set1i<U>(o.labels.dims.y - 1);
    lmz = set1i<U>(o.labels.dims.z - 1);
    lsy = set1i<U>(int(o.labels.strideY));
    lsz = set1i<U>(int(o.labels.strideZ));
    zero = set1<U>(0.0f);
    onef = set1<U>(1.0f);
    slope = set1<U>(o.slope);
    icpt = set1<U>(o.icpt);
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

  VOBJ_AI Pos position(Vf px, Vf py, Vf pz) const {
    Pos q;
    q.px = px;
    q.py = py;
    q.pz = pz;
    q.flx = floorV(px);
    q.fly = floorV(py);
    q.flz = floorV(pz);
    q.ix = clampI(cvtt(q.flx), loX, hiX);
    q.iy = clampI(cvtt(q.fly), loX, hiY);
    q.iz = clampI(cvtt(q.flz), loX, hiZ);
    // Axis indices: a = cl(i), the cell's first corner.
    q.ax = clampI(q.ix, n1, nx);
    q.ay = clampI(q.iy, n1, ny);
    q.az = clampI(q.iz, n1, nz);
    return q;
  }

  // Lanes of `mask` whose cell's octree leaf is visible (all of them without empty-space skipping).
  VOBJ_AI unsigned leafVisible(const Pos& q, unsigned mask) const {
    if (!o.skip) return mask;
    const int s = o.leafShift;
    const Vi leaf = iadd(sraV(q.ax, s), imul(lnx, iadd(sraV(q.ay, s), imul(lny, sraV(q.az, s)))));
    const Vi lb = iand(gather32<1>(o.leafBits, leaf), set1i<U>(0xFF));
    return mask & ~bits(icmpeq(lb, n1));
  }

  // Prefetches what the sample at positions p will read: the four corner-record rows of the cell
  // (records), else the twelve voxel rows of the value and the gradient (rows y - 1 .. y + 2 at
  // z and z + 1, rows y and y + 1 at z - 1 and z + 2). Rows across a brick border are missed
  // (a prefetch of a wrong line is harmless); positions outside the grid are clamped.
  VOBJ_AI void prefetch(Vf px, Vf py, Vf pz) const {
    const Vi a = iadd(offX(clampI(cvtt(px), n1, nx)),
                      iadd(offY(clampI(cvtt(py), n1, ny)), offZ(clampI(cvtt(pz), n1, nz))));
    alignas(64) std::int32_t ai[N];
    storeI(ai, a);
    // Integer address arithmetic: a row offset may point outside the allocation.
    const bool rec = o.records != nullptr;
    const std::uintptr_t b =
        reinterpret_cast<std::uintptr_t>(rec ? static_cast<const void*>(o.records) : o.voxels);
    const std::uintptr_t size = rec ? 8 : sizeof(T);
    const int rows = rec ? 4 : 12;
    for (int l = 0; l < N; ++l) {
      const std::uintptr_t p = b + size * std::uintptr_t(std::uint32_t(ai[l]));
      for (int r = 0; r < rows; ++r)
        hwy::Prefetch(reinterpret_cast<const char*>(p + std::uintptr_t(rowOffset[r])));
    }
  }

  // Classification, part 1: the region of every lane (PreparedObject::regionAt(labelAccess.at(p)))
  // and its table and material as lane vectors; one broadcast when all working lanes share one.
  // regionOut (when given) receives every lane's region index.
  VOBJ_AI void region(const Pos& q, unsigned work, Region& R, std::int32_t* regionOut = nullptr) const {
    alignas(64) std::int32_t reg[N] = {};
    if (o.labelled) {
      const LabelAccessor& la = o.labels;
      const Vf h = set1<U>(0.5f);
      const Vi qx = clampI(cvtt(floorV(add(q.px, h))), n1, lmx);
      const Vi qy = clampI(cvtt(floorV(add(q.py, h))), n1, lmy);
      const Vi qz = clampI(cvtt(floorV(add(q.pz, h))), n1, lmz);
      const Vi li = iadd(qx, iadd(imul(qy, lsy), imul(qz, lsz)));
      Vi lab;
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
          lab = cvtt(asFloat(gatherExact<float>(la.data, li)));
          break;
      }
      alignas(64) std::int32_t labs[N];
      storeI(labs, lab);
      int first = -1;
      for (int l = 0; l < N; ++l) {
        const int lv = labs[l];
        reg[l] = lv >= 0 && lv < o.regionOfLabelSize ? o.regionOfLabel[lv] : 0;
        if ((work >> l) & 1u) {
          if (first < 0) first = reg[l];
          R.uniform &= reg[l] == first;
        }
      }
    }
    if (regionOut) std::memcpy(regionOut, reg, sizeof reg);
    const PacketObject::Region& r0 = o.regions[std::size_t(reg[std::countr_zero(work)])];
    R.shininess = unsigned(r0.material.shininess);
    if (R.uniform) {
      R.tLo = set1<U>(r0.tableLo);
      R.tScale = set1<U>(r0.tableScale);
      R.tLast = set1<U>(float(r0.tableSize - 1));
      R.tMax = set1i<U>(r0.tableSize - 2);
      R.amb = set1<U>(r0.material.ambient);
      R.dif = set1<U>(r0.material.diffuse);
      R.spc = set1<U>(r0.material.specular);
      R.emr = set1<U>(r0.material.emissive.r);
      R.emg = set1<U>(r0.material.emissive.g);
      R.emb = set1<U>(r0.material.emissive.b);
      R.shinV = n1;
      for (int l = 0; l < N; ++l) R.tables[l] = reinterpret_cast<const float*>(r0.table);
      return;
    }
    alignas(64) float f[9][N];
    alignas(64) std::int32_t n[2][N];
    for (int l = 0; l < N; ++l) {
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
      R.tables[l] = reinterpret_cast<const float*>(rg.table);
    }
    R.tLo = loadV<U>(f[0]);
    R.tScale = loadV<U>(f[1]);
    R.tLast = loadV<U>(f[2]);
    R.amb = loadV<U>(f[3]);
    R.dif = loadV<U>(f[4]);
    R.spc = loadV<U>(f[5]);
    R.emr = loadV<U>(f[6]);
    R.emg = loadV<U>(f[7]);
    R.emb = loadV<U>(f[8]);
    R.tMax = loadI<U>(n[0]);
    R.shinV = loadI<U>(n[1]);
  }

  VOBJ_AI Vf at(Vi u, Vi v) const { return gatherVoxel(base, iadd(u, v)); }
  // Voxels (i, i + 1) of a row. With 16-bit voxels one 4-byte load reads both where voxel
  // i + 1 follows voxel i in memory (not across a brick border or the clamped volume edge);
  // only when some working lane is not so does the row take a second load, blended in there.
  VOBJ_AI void pair(const Cell& c, Vi yz, Vf& v0, Vf& v1) const {
    if constexpr (sizeof(T) == 2) {
      const Vi p = gather32<2>(base, iadd(c.x0, yz));
      if constexpr (std::is_same_v<T, std::int16_t>) {
        v0 = cvt(srai<16>(slli<16>(p)));
        v1 = cvt(srai<16>(p));
      } else {
        v0 = cvt(iand(p, set1i<U>(0xFFFF)));
        v1 = cvt(srli<16>(p));
      }
      if (!c.allAdjacent) v1 = sel(c.adj, v1, at(c.x1, yz));
    } else {
      v0 = at(c.x0, yz);
      v1 = at(c.x1, yz);
    }
  }

  // Reconstruction: the cell's corner addresses and its eight values, from the gradient records
  // where every working lane's cell has all its corners inside the grid (0 <= i <= dims - 2 per
  // axis: there the records hold exactly the voxels and differences gradient() computes).
  VOBJ_AI void cell(const Pos& q, unsigned work, Cell& c) const {
    c.fx = sub(q.px, q.flx);
    c.fy = sub(q.py, q.fly);
    c.fz = sub(q.pz, q.flz);
    c.x0 = offX(q.ax);
    c.x1 = offX(clampI(iadd(q.ix, one), n1, nx));
    c.y0 = offY(q.ay);
    c.y1 = offY(clampI(iadd(q.iy, one), n1, ny));
    c.z0 = offZ(q.az);
    c.z1 = offZ(clampI(iadd(q.iz, one), n1, nz));
    c.y0z0 = iadd(c.y0, c.z0);
    c.y1z0 = iadd(c.y1, c.z0);
    c.y0z1 = iadd(c.y0, c.z1);
    c.y1z1 = iadd(c.y1, c.z1);
    c.adj = icmpeq(iadd(c.x0, one), c.x1);
    c.allAdjacent = ((bits(c.adj) | ~work) & kAll) == kAll;
    const Vi m1 = set1i<U>(-1);
    const Vm inner =
        mand(mand(mand(icmpgt(q.ix, m1), icmpgt(nx, q.ix)), mand(icmpgt(q.iy, m1), icmpgt(ny, q.iy))),
             mand(icmpgt(q.iz, m1), icmpgt(nz, q.iz)));
    c.records = o.records != nullptr && ((bits(inner) | ~work) & kAll) == kAll;
    if (c.records) {
      recordSamples += unsigned(std::popcount(work));
      recordRow(o.records, iadd(c.x0, c.y0z0), iadd(c.x1, c.y0z0), c.allAdjacent, c.R[0]);
      recordRow(o.records, iadd(c.x0, c.y1z0), iadd(c.x1, c.y1z0), c.allAdjacent, c.R[1]);
      recordRow(o.records, iadd(c.x0, c.y0z1), iadd(c.x1, c.y0z1), c.allAdjacent, c.R[2]);
      recordRow(o.records, iadd(c.x0, c.y1z1), iadd(c.x1, c.y1z1), c.allAdjacent, c.R[3]);
      const auto val = [&](const Rec<U>& p) VOBJ_AI { return o.recordsUnsigned ? lo16u(p) : lo16(p); };
      c.c000 = val(c.R[0][0]);
      c.c100 = val(c.R[0][2]);
      c.c010 = val(c.R[1][0]);
      c.c110 = val(c.R[1][2]);
      c.c001 = val(c.R[2][0]);
      c.c101 = val(c.R[2][2]);
      c.c011 = val(c.R[3][0]);
      c.c111 = val(c.R[3][2]);
    } else {
      pair(c, c.y0z0, c.c000, c.c100);
      pair(c, c.y1z0, c.c010, c.c110);
      pair(c, c.y0z1, c.c001, c.c101);
      pair(c, c.y1z1, c.c011, c.c111);
    }
  }
  // detail::value(): trilinear, x first, then y, then z.
  VOBJ_AI Vf value(const Cell& c) const {
    const Vf c00 = lerp(c.c000, c.c100, c.fx), c10 = lerp(c.c010, c.c110, c.fx);
    const Vf c01 = lerp(c.c001, c.c101, c.fx), c11 = lerp(c.c011, c.c111, c.fx);
    return lerp(lerp(c00, c10, c.fy), lerp(c01, c11, c.fy), c.fz);
  }

  // Classification, part 2: classifyShade()'s physical value and TransferTable::lookup(): rgb
  // and alpha of every lane.
  VOBJ_AI void classify(Vf stored, const Region& R, Vf& r, Vf& g, Vf& b, Vf& alpha) const {
    const Vf value = add(mul(stored, slope), icpt);
    Vf x = mul(sub(value, R.tLo), R.tScale);
    x = zeroUnless(cmpgt(x, zero), x);
    x = sel(cmplt(x, R.tLast), x, R.tLast);
    const Vi ti = imin(cvtt(x), R.tMax);
    const Vf tf = sub(x, cvt(ti));
    Vf e[8];
    tableEntries(R.tables, ti, e);
    alpha = lerp(e[3], e[7], tf);
    r = lerp(e[0], e[4], tf);
    g = lerp(e[1], e[5], tf);
    b = lerp(e[2], e[6], tf);
  }

  // Gradient: detail::gradient() (voxel central differences at the cell's corners, interpolated
  // trilinearly), then classifyShade()'s 0.5 * gradient * slope carried to world space
  // (gradientToWorld, glm mat3 * vec3).
  VOBJ_AI void gradient(const Pos& q, const Cell& c, Vf& wx, Vf& wy, Vf& wz) const {
    const Vf fx = c.fx, fy = c.fy, fz = c.fz;
    Vf gx, gy, gz;
    if (c.records) {
      // The records' corner differences, interpolated as below.
      const auto d = [&](int row, int ch) VOBJ_AI {
        return ch == 0 ? hi16(c.R[row][0]) : ch == 1 ? lo16(c.R[row][1]) : hi16(c.R[row][1]);
      };
      const auto d1 = [&](int row, int ch) VOBJ_AI {
        return ch == 0 ? hi16(c.R[row][2]) : ch == 1 ? lo16(c.R[row][3]) : hi16(c.R[row][3]);
      };
      const auto axis = [&](int ch) VOBJ_AI {
        const Vf e00 = lerp(d(0, ch), d1(0, ch), fx), e10 = lerp(d(1, ch), d1(1, ch), fx);
        const Vf e01 = lerp(d(2, ch), d1(2, ch), fx), e11 = lerp(d(3, ch), d1(3, ch), fx);
        return lerp(lerp(e00, e10, fy), lerp(e01, e11, fy), fz);
      };
      gx = axis(0);
      gy = axis(1);
      gz = axis(2);
    } else {
      // The 24 voxels beyond the cell.
      const Vi xm = offX(clampI(isub(q.ix, one), n1, nx));
      const Vi x2 = offX(clampI(iadd(q.ix, two), n1, nx));
      const Vi ym = offY(clampI(isub(q.iy, one), n1, ny));
      const Vi y2 = offY(clampI(iadd(q.iy, two), n1, ny));
      const Vi zm = offZ(clampI(isub(q.iz, one), n1, nz));
      const Vi z2 = offZ(clampI(iadd(q.iz, two), n1, nz));
      const Vf dx00 = lerp(sub(c.c100, at(xm, c.y0z0)), sub(at(x2, c.y0z0), c.c000), fx);
      const Vf dx10 = lerp(sub(c.c110, at(xm, c.y1z0)), sub(at(x2, c.y1z0), c.c010), fx);
      const Vf dx01 = lerp(sub(c.c101, at(xm, c.y0z1)), sub(at(x2, c.y0z1), c.c001), fx);
      const Vf dx11 = lerp(sub(c.c111, at(xm, c.y1z1)), sub(at(x2, c.y1z1), c.c011), fx);
      gx = lerp(lerp(dx00, dx10, fy), lerp(dx01, dx11, fy), fz);
      // Rows one voxel off in y or z: (i, i + 1) pairs.
      Vf a0[8], a1[8];
      pair(c, iadd(ym, c.z0), a0[0], a1[0]);
      pair(c, iadd(y2, c.z0), a0[1], a1[1]);
      pair(c, iadd(ym, c.z1), a0[2], a1[2]);
      pair(c, iadd(y2, c.z1), a0[3], a1[3]);
      pair(c, iadd(c.y0, zm), a0[4], a1[4]);
      pair(c, iadd(c.y1, zm), a0[5], a1[5]);
      pair(c, iadd(c.y0, z2), a0[6], a1[6]);
      pair(c, iadd(c.y1, z2), a0[7], a1[7]);
      const Vf dy00 = lerp(sub(c.c010, a0[0]), sub(c.c110, a1[0]), fx);
      const Vf dy10 = lerp(sub(a0[1], c.c000), sub(a1[1], c.c100), fx);
      const Vf dy01 = lerp(sub(c.c011, a0[2]), sub(c.c111, a1[2]), fx);
      const Vf dy11 = lerp(sub(a0[3], c.c001), sub(a1[3], c.c101), fx);
      gy = lerp(lerp(dy00, dy10, fy), lerp(dy01, dy11, fy), fz);
      const Vf dz00 = lerp(sub(c.c001, a0[4]), sub(c.c101, a1[4]), fx);
      const Vf dz10 = lerp(sub(c.c011, a0[5]), sub(c.c111, a1[5]), fx);
      const Vf dz01 = lerp(sub(a0[6], c.c000), sub(a1[6], c.c100), fx);
      const Vf dz11 = lerp(sub(a0[7], c.c010), sub(a1[7], c.c110), fx);
      gz = lerp(lerp(dz00, dz10, fy), lerp(dz01, dz11, fy), fz);
    }
    const glm::mat3& M = o.gradientToWorld;
    const Vf half = set1<U>(0.5f);
    const Vf hx = mul(mul(half, gx), slope), hy = mul(mul(half, gy), slope), hz = mul(mul(half, gz), slope);
    wx = add(add(mul(set1<U>(M[0][0]), hx), mul(set1<U>(M[1][0]), hy)), mul(set1<U>(M[2][0]), hz));
    wy = add(add(mul(set1<U>(M[0][1]), hx), mul(set1<U>(M[1][1]), hy)), mul(set1<U>(M[2][1]), hz));
    wz = add(add(mul(set1<U>(M[0][2]), hx), mul(set1<U>(M[1][2]), hy)), mul(set1<U>(M[2][2]), hz));
  }

  // detail::specularPower() for an integer exponent, lane-wise.
  VOBJ_AI Vf specularPower(Vf base, const Region& R) const {
    Vf pw = onef, pb = base;
    if (R.uniform) {
      // A lane whose base fell below 1e-18 returns 0 (specularPower()); its base is zeroed then,
      // so "still alive" is just !(base < 1e-18) of the current base, no running mask.
      Vm alive = cmpnlt(onef, zero);  // every lane
      for (unsigned ex = R.shininess;;) {
        if (ex & 1u) pw = mul(pw, pb);
        ex >>= 1u;
        if (ex == 0u) break;
        alive = cmpnlt(pb, set1<U>(1e-18f));
        pb = zeroUnless(alive, mul(pb, pb));
      }
      return zeroUnless(alive, pw);
    }
    // Exponents differ per lane: a lane's result is fixed when its loop would return.
    Vi ev = R.shinV;
    Vm fin = cmplt(onef, zero);
    Vf res = zero;
    while (true) {
      pw = sel(icmpeq(iand(ev, one), one), mul(pw, pb), pw);
      ev = srli<1>(ev);
      const Vm endNow = mandnot(fin, icmpeq(ev, n1));
      res = sel(endNow, pw, res);
      fin = mor(fin, endNow);
      if (bits(fin) == kAll) break;
      fin = mor(fin, cmplt(pb, set1<U>(1e-18f)));  // returns 0
      if (bits(fin) == kAll) break;
      pb = mul(pb, pb);
    }
    return res;
  }

  // Lighting: detail::shadeInline(), two-sided Blinn-Phong of rgb with world gradient w.
  VOBJ_AI void light(const Region& R, Vf wx, Vf wy, Vf wz, Vf tvx, Vf tvy, Vf tvz, Vf& r, Vf& g,
                     Vf& b) const {
    const Vf len = sqrtV(dot3(wx, wy, wz, wx, wy, wz));
    const Vf cr = add(R.emr, mul(r, R.amb)), cg = add(R.emg, mul(g, R.amb)), cb = add(R.emb, mul(b, R.amb));
    const Vm lit = cmpgt(len, set1<U>(1e-6f));
    Vf fr = cr, fg = cg, fb = cb;  // flat: fully lit diffuse, no highlight
    Vf sr = cr, sg = cg, sb = cb;  // oriented
    const Vf inv = div(onef, len);
    Vf nxv = mul(wx, inv), nyv = mul(wy, inv), nzv = mul(wz, inv);
    Vf ndv = dot3(nxv, nyv, nzv, tvx, tvy, tvz);
    const Vm flip = cmplt(ndv, zero);
    nxv = negIf(flip, nxv);
    nyv = negIf(flip, nyv);
    nzv = negIf(flip, nzv);
    ndv = negIf(flip, ndv);
    ndv = maxV(ndv, zero);  // std::max(0, ndv): NaN -> 0
    for (const FrameLights::L& li : o.lights->lights) {
      const Vf ir = set1<U>(li.intensity.r), ig = set1<U>(li.intensity.g), ib = set1<U>(li.intensity.b);
      const Vf rd = mul(r, R.dif), gd = mul(g, R.dif), bd = mul(b, R.dif);
      fr = add(fr, mul(rd, ir));
      fg = add(fg, mul(gd, ig));
      fb = add(fb, mul(bd, ib));
      Vf ndl = ndv, ndh = ndv;
      if (!li.headlight) {
        const Vf lx = set1<U>(li.toLight.x), ly = set1<U>(li.toLight.y), lz = set1<U>(li.toLight.z);
        ndl = maxV(dot3(nxv, nyv, nzv, lx, ly, lz), zero);
        Vf hxv = add(lx, tvx), hyv = add(ly, tvy), hzv = add(lz, tvz);
        const Vf is = div(onef, sqrtV(dot3(hxv, hyv, hzv, hxv, hyv, hzv)));
        hxv = mul(hxv, is);
        hyv = mul(hyv, is);
        hzv = mul(hzv, is);
        ndh = maxV(dot3(nxv, nyv, nzv, hxv, hyv, hzv), zero);
      }
      const Vf spec = zeroUnless(cmpgt(ndh, zero), specularPower(ndh, R));
      const Vf dn = mul(R.dif, ndl), ss = mul(R.spc, spec);
      sr = add(sr, mul(add(mul(r, dn), ss), ir));
      sg = add(sg, mul(add(mul(g, dn), ss), ig));
      sb = add(sb, mul(add(mul(b, dn), ss), ib));
    }
    r = sel(lit, sr, fr);
    g = sel(lit, sg, fg);
    b = sel(lit, sb, fb);
  }

  // sampleObject() for the lanes of `work`: returns the lanes with non-zero alpha and for them
  // r, g, b (shaded) and alphaOut (opacity).
  VOBJ_AI unsigned shade(const Pos& q, unsigned work, Vf tvx, Vf tvy, Vf tvz, Vf& r, Vf& g, Vf& b,
                         Vf& alpha) const {
    Region R;
    region(q, work, R);
    Cell c;
    cell(q, work, c);
    classify(value(c), R, r, g, b, alpha);
    const unsigned contrib = work & bits(cmpgt(alpha, zero));
    if (contrib && o.shading) {
      Vf wx, wy, wz;
      gradient(q, c, wx, wy, wz);
      light(R, wx, wy, wz, tvx, tvy, tvz, r, g, b);
    }
    return contrib;
  }
};

// sampleObjectPreIntegrated() for the lanes of `work`: the front and back values at positions qf
// and qb, each lane's colour and opacity from its region's tables by the scalar
// classifyPreIntegrated() itself, the gradient and lighting at q.
template <int U, class T>
VOBJ_AI inline unsigned shadePreIntegrated(const ObjectKernel<U, T>& K, const typename ObjectKernel<U, T>::Pos& q,
                                           const typename ObjectKernel<U, T>::Pos& qf,
                                           const typename ObjectKernel<U, T>::Pos& qb, unsigned work, V<U> tvx,
                                           V<U> tvy, V<U> tvz, V<U>& r, V<U>& g, V<U>& b, V<U>& alpha) {
  constexpr int N = U * kV;
  typename ObjectKernel<U, T>::Region R;
  alignas(64) std::int32_t reg[N];
  K.region(q, work, R, reg);
  typename ObjectKernel<U, T>::Cell cf, cb;
  K.cell(qf, work, cf);
  K.cell(qb, work, cb);
  alignas(64) float sf[N], sb[N], c[4][N] = {};
  storeV(sf, add(mul(K.value(cf), K.slope), K.icpt));
  storeV(sb, add(mul(K.value(cb), K.slope), K.icpt));
  forEachLane(work, [&](int l) {
    const PacketObject::Region& rg = K.o.regions[std::size_t(reg[l])];
    const glm::vec4 e = classifyPreIntegrated(*rg.transfer, *rg.preIntegrated, sf[l], sb[l]);
    for (int ch = 0; ch < 4; ++ch) c[ch][l] = e[ch];
  });
  r = loadV<U>(c[0]);
  g = loadV<U>(c[1]);
  b = loadV<U>(c[2]);
  alpha = loadV<U>(c[3]);
  const unsigned contrib = work & bits(cmpgt(alpha, K.zero));
  if (contrib && K.o.shading) {
    typename ObjectKernel<U, T>::Cell cm;
    K.cell(q, contrib, cm);
    V<U> wx, wy, wz;
    K.gradient(q, cm, wx, wy, wz);
    K.light(R, wx, wy, wz, tvx, tvy, tvz, r, g, b);
  }
  return contrib;
}

// The front and back positions of pre-integration: t = float(double(2k -/+ 1) * (step / 2)).
template <int U, class P>
VOBJ_AI inline void halfStepPositions(const P& position, I<U> k, double stepMm, V<U>* f, V<U>* b) {
  const I<U> k2 = iadd(k, k), one = set1i<U>(1);
  position(sampleT(isub(k2, one), 0.5 * stepMm), f[0], f[1], f[2]);
  position(sampleT(iadd(k2, one), 0.5 * stepMm), b[0], b[1], b[2]);
}

// ---------------------------------------------------------------------------------------------
// The mono kernel: the segments queued at one brick, one per lane, refilled as they leave it.
template <int U, class T>
void run(const PacketObject& o, const PacketRays& rays, const glm::ivec3& brick, const std::uint32_t* queue,
         std::size_t count, PacketCounters& counters, const PacketHooks& hooks) {
  using K_ = ObjectKernel<U, T>;
  constexpr int N = K_::N;
  constexpr unsigned kAll = K_::kAll;
  const K_ K(o);
  Lanes<U> L;
  std::memset(&L, 0, sizeof(L));
  unsigned active = 0;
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
      active |= 1u << l;
      return;
    }
    // No segment left: park the lane on a harmless state (sample 0 of a zero ray: cell 0).
    L.ox[l] = L.oy[l] = L.oz[l] = L.dx[l] = L.dy[l] = L.dz[l] = 0.0f;
    L.park(l);
  };
  const auto release = [&](int l) {
    L.finish(l, rays);
    active &= ~(1u << l);
  };
  for (int l = 0; l < N; ++l) fill(l);

  const int bshift = o.brickShift;
  const I<U> bx = set1i<U>(brick.x), by = set1i<U>(brick.y), bz = set1i<U>(brick.z);
  const V<U> et = set1<U>(rays.earlyTermination);
  const I<U> ahead = set1i<U>(kPrefetchSteps);

  while (active) {
    ++counters.steps;
    const I<U> k = loadI<U>(L.k);
    V<U> px, py, pz;
    L.position(sampleT(k, rays.stepMm), px, py, pz);
    const typename K_::Pos q = K.position(px, py, pz);
    const unsigned inBrick = bits(mand(mand(icmpeq(sraV(q.ax, bshift), bx), icmpeq(sraV(q.ay, bshift), by)),
                                       icmpeq(sraV(q.az, bshift), bz))) &
                             active;
    // Lanes whose segment left the brick: on to the next visible brick (place()).
    forEachLane(active & ~inBrick, [&](int l) {
      rays.segs[L.seg[l]].k = L.k[l];
      release(l);
      hooks.leave(hooks.ctx, L.seg[l]);
    });
    // Software prefetch of the voxels of every lane's sample kPrefetchSteps ahead: the brick's
    // rows are in L2 at best, and a step's loads depend on a long chain of arithmetic. Every
    // other step: consecutive samples mostly share their rows' cache lines, and the prefetch's
    // own instructions cost.
    if ((counters.steps & 1u) == 0u) {
      V<U> ax, ay, az;
      L.position(sampleT(iadd(k, ahead), rays.stepMm), ax, ay, az);
      K.prefetch(ax, ay, az);
    }
    const unsigned work = K.leafVisible(q, inBrick);
    counters.leafSkipped += unsigned(std::popcount(inBrick & ~work));
    unsigned term = 0;
    if (work) {
      ++counters.shadeCalls;
      counters.samples += unsigned(std::popcount(work));
      if (hooks.record) forEachLane(work, [&](int l) { hooks.record(hooks.ctx, L.pixel[l], L.k[l]); });
      V<U> r, g, b, alpha;
      unsigned contrib;
      if (o.preIntegrated) {
        V<U> f[3], bk[3];
        halfStepPositions<U>([&](V<U> t, V<U>& x, V<U>& y, V<U>& z) { L.position(t, x, y, z); }, k, rays.stepMm, f,
                             bk);
        contrib = shadePreIntegrated(K, q, K.position(f[0], f[1], f[2]), K.position(bk[0], bk[1], bk[2]), work,
                                     loadV<U>(L.tx), loadV<U>(L.ty), loadV<U>(L.tz), r, g, b, alpha);
      } else {
        contrib = K.shade(q, work, loadV<U>(L.tx), loadV<U>(L.ty), loadV<U>(L.tz), r, g, b, alpha);
      }
      if (contrib) {
        L.composite(contrib, r, g, b, alpha);
        counters.shaded += unsigned(std::popcount(contrib));
        term = contrib & bits(cmpge(loadV<U>(L.aa), et));
        counters.earlyTerminations += unsigned(std::popcount(term));
        forEachLane(term, [&](int l) {
          rays.done[L.pixel[l]] = 1;
          release(l);
          fill(l);
        });
      }
    }
    // Advance the lanes still in the brick; finished segments make room for queued ones.
    forEachLane(L.advance(inBrick & ~term), [&](int l) {
      rays.segs[L.seg[l]].k = L.k[l];
      release(l);
      fill(l);
    });
    for (unsigned d = active ^ kAll; d && next < count; d &= d - 1) fill(std::countr_zero(d));
  }
  counters.recordSamples += K.recordSamples;
}

// ---------------------------------------------------------------------------------------------
// The multi kernel: lanes are multi-object segments; at every sample each active object is
// sampled and composited in scene order, then the ray's termination is tested.

template <int U>
struct alignas(64) MultiLanes {
  static constexpr int N = U * kV;
  float ox[8][N], oy[8][N], oz[8][N], dx[8][N], dy[8][N], dz[8][N];  // [object][lane]
};
// One object's step: positions from the lanes' rays for this object, leaf test, shading; returns
// the contributing lanes (worked: the lanes sampled). `kernel` is the object's ObjectKernel.
template <int U, class T>
unsigned multiObjectStep(const void* kernel, const MultiLanes<U>& ml, int j, I<U> k, double stepMm, V<U> t,
                         unsigned active, V<U> tvx, V<U> tvy, V<U> tvz, V<U>& r, V<U>& g, V<U>& b, V<U>& alpha,
                         unsigned& worked) {
  const ObjectKernel<U, T>& K = *static_cast<const ObjectKernel<U, T>*>(kernel);
  const auto position = [&](V<U> s, V<U>& x, V<U>& y, V<U>& z) VOBJ_AI {
    x = add(loadV<U>(ml.ox[j]), mul(loadV<U>(ml.dx[j]), s));
    y = add(loadV<U>(ml.oy[j]), mul(loadV<U>(ml.dy[j]), s));
    z = add(loadV<U>(ml.oz[j]), mul(loadV<U>(ml.dz[j]), s));
  };
  V<U> px, py, pz;
  position(t, px, py, pz);
  const typename ObjectKernel<U, T>::Pos q = K.position(px, py, pz);
  worked = K.leafVisible(q, active);
  if (!worked) return 0;
  if (K.o.preIntegrated) {
    V<U> f[3], bk[3];
    halfStepPositions<U>(position, k, stepMm, f, bk);
    return shadePreIntegrated(K, q, K.position(f[0], f[1], f[2]), K.position(bk[0], bk[1], bk[2]), worked, tvx, tvy,
                              tvz, r, g, b, alpha);
  }
  return K.shade(q, worked, tvx, tvy, tvz, r, g, b, alpha);
}

template <int U>
void multi(const PacketObject* const* objects, const std::size_t* objectIndex, int objectCount,
           const PacketRays& rays, const MultiSeg* segs, std::size_t count, PacketCounters* counters,
           const PacketHooks& hooks) {
  using StepFn = unsigned (*)(const void*, const MultiLanes<U>&, int, I<U>, double, V<U>, unsigned, V<U>, V<U>, V<U>,
                              V<U>&, V<U>&, V<U>&, V<U>&, unsigned&);
  using AnyKernel = std::variant<std::monostate, ObjectKernel<U, std::uint8_t>, ObjectKernel<U, std::int16_t>,
                                 ObjectKernel<U, std::uint16_t>, ObjectKernel<U, float>>;
  constexpr int N = U * kV;
  AnyKernel kernels[8];
  const void* kernel[8];
  StepFn fns[8];
  for (int j = 0; j < objectCount; ++j)
    visitVoxelType(objects[j]->type, [&](auto tag) {
      using T = decltype(tag);
      kernel[j] = &kernels[j].template emplace<ObjectKernel<U, T>>(*objects[j]);
      fns[j] = &multiObjectStep<U, T>;
    });
  Lanes<U> L;
  MultiLanes<U> ml;
  std::memset(&L, 0, sizeof(L));
  std::memset(&ml, 0, sizeof(ml));
  unsigned active = 0;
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
      active |= 1u << l;
      return;
    }
    for (int j = 0; j < objectCount; ++j)
      ml.ox[j][l] = ml.oy[j][l] = ml.oz[j][l] = ml.dx[j][l] = ml.dy[j][l] = ml.dz[j][l] = 0.0f;
    L.park(l);
  };
  const auto release = [&](int l) {
    L.finish(l, rays);
    active &= ~(1u << l);
  };
  for (int l = 0; l < N; ++l) fill(l);
  const V<U> et = set1<U>(rays.earlyTermination);
  while (active) {
    const I<U> k = loadI<U>(L.k);
    const V<U> t = sampleT(k, rays.stepMm);
    const V<U> tvx = loadV<U>(L.tx), tvy = loadV<U>(L.ty), tvz = loadV<U>(L.tz);
    unsigned any = 0;
    for (int j = 0; j < objectCount; ++j) {
      V<U> r, g, b, alpha;
      unsigned worked = 0;
      const unsigned contrib =
          fns[j](kernel[j], ml, j, k, rays.stepMm, t, active, tvx, tvy, tvz, r, g, b, alpha, worked);
      counters[j].leafSkipped += unsigned(std::popcount(active & ~worked));
      counters[j].samples += unsigned(std::popcount(worked));
      if (hooks.recordObject)
        forEachLane(worked,
                    [&](int l) { hooks.recordObject(hooks.ctx, L.pixel[l], objectIndex[j], L.k[l]); });
      if (!contrib) continue;
      any |= contrib;
      counters[j].shaded += unsigned(std::popcount(contrib));
      L.composite(contrib, r, g, b, alpha);
    }
    // Early ray termination after every object at the sample, on rays that got a contribution.
    const unsigned term = any & bits(cmpge(loadV<U>(L.aa), et));
    counters[0].earlyTerminations += unsigned(std::popcount(term));
    forEachLane(term, [&](int l) {
      rays.done[L.pixel[l]] = 1;
      release(l);
      fill(l);
    });
    forEachLane(L.advance(active & ~term), [&](int l) {
      release(l);
      fill(l);
    });
  }
  for (int j = 0; j < objectCount; ++j)
    visitVoxelType(objects[j]->type, [&](auto tag) {
      counters[j].recordSamples +=
          static_cast<const ObjectKernel<U, decltype(tag)>*>(kernel[j])->recordSamples;
    });
}

#undef VOBJ_AI

}  // namespace vobj::render::detail::HWY_NAMESPACE
HWY_AFTER_NAMESPACE();
#endif  // HWY_TARGET != HWY_SCALAR

#endif  // per-target include guard
