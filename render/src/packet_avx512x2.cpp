// The packet kernels for AVX-512 with 32 lanes: every value is two 16-lane vectors of
// packet_avx512_ops.inc, so each operation of packet_kernel.inc is issued for two independent
// halves back to back and the two halves' dependency chains overlap (11-13% faster than 16 lanes
// on the ACRIN CT at 512x512, 13-18% at `vobj bench layout --ceiling`; docs/performance.md).
// The default where the CPU has AVX-512 F, BW, DQ and VL (mono_packet.cpp). Compiled with
// -ffp-contract=off like packet_avx512.cpp: every lane keeps the scalar code's bits.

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

namespace vobj::render::detail::avx512x2 {
namespace {

namespace h {  // one half: the 16-lane vocabulary
#include "packet_avx512_ops.inc"
}  // namespace h

#include "packet_x2_ops.inc"

}  // namespace

#include "packet_kernel.inc"

}  // namespace vobj::render::detail::avx512x2

#pragma GCC pop_options
#endif
