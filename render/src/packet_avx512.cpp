// The packet kernels for AVX-512 (F, BW, DQ, VL): 16 lanes (packet_kernel.inc over the backend
// below), with mask registers for lane masks and hardware gathers (one vpgatherdd per 16 loads:
// about as fast as 16 scalar loads and inserts on the machine this was measured on, and 30 fewer
// instructions). Used only where the CPU reports all four extensions (mono_packet.cpp). Compiled
// with -ffp-contract=off (render/CMakeLists.txt): AVX-512 implies FMA, which must not fuse the
// kernels' multiply-adds, so every lane keeps the scalar code's bits.

// GCC 12's _mm512_undefined_*() (self-initialised on purpose) trips -Wuninitialized in every
// intrinsic that takes an undefined pass-through; the warnings are off for the header only.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wuninitialized"
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#include <immintrin.h>
#pragma GCC diagnostic pop

#include <bit>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <type_traits>
#include <variant>

#include "mono_packet.h"

#if defined(__x86_64__)
#pragma GCC push_options
#pragma GCC target("avx512f,avx512bw,avx512dq,avx512vl")

namespace vobj::render::detail::avx512 {
namespace {

#include "packet_avx512_ops.inc"

}  // namespace

#include "packet_kernel.inc"

}  // namespace vobj::render::detail::avx512

#pragma GCC pop_options
#endif
