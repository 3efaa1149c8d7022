// The packet kernels for AVX2 with 16 lanes. Every value is two 8-lane vectors of
// packet_avx2_ops.inc, so each operation of packet_kernel.inc is issued for two independent halves
// back to back and their dependency chains overlap, as in packet_avx512x2.cpp. On the ACRIN CT at
// 256x256 this is 5-12% faster than 8 lanes (docs/performance.md). It is the default on CPUs with
// AVX2 and without AVX-512 (mono_packet.cpp). Like packet_avx2.cpp it is compiled with
// -ffp-contract=off, so every lane keeps the scalar code's bits.

#include <immintrin.h>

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
#pragma GCC target("avx2")

namespace vobj::render::detail::avx2x2 {
namespace {

namespace h {  // one half: the 8-lane vocabulary
#include "packet_avx2_ops.inc"
}  // namespace h

#include "packet_x2_ops.inc"

}  // namespace

#include "packet_kernel.inc"

}  // namespace vobj::render::detail::avx2x2

#pragma GCC pop_options
#endif
