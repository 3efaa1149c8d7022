// The packet kernels for AVX2: 8 lanes (packet_kernel.inc over the backend below). Only the
// functions between the target pragmas use AVX2; everything included above them is compiled for
// the baseline target, so no inline function of a shared header is ever emitted with AVX2
// instructions. Compiled with -ffp-contract=off (render/CMakeLists.txt).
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

namespace vobj::render::detail::avx2 {
namespace {

#include "packet_avx2_ops.inc"

}  // namespace

#include "packet_kernel.inc"

}  // namespace vobj::render::detail::avx2

#pragma GCC pop_options
#endif
