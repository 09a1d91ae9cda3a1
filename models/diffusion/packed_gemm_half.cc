// The half-precision weights' kernel: compiled with -mavx2 -mfma -mf16c (see
// models/CMakeLists.txt) and called only where the CPU has all three (packed_gemm.cc),
// so the widening of 8 halves to 8 floats is one vcvtph2ps. Nothing else lives here:
// every function this file defines runs only on such a CPU.
#if defined(__x86_64__)
#include <immintrin.h>

#include <cstdint>

#include "models/diffusion/packed_gemm_kernel.h"

namespace glimpse::internal {

template <>
[[gnu::always_inline]] inline void HalfToFloat<8>(const std::uint16_t* h, float* out) {
  _mm256_storeu_ps(out, _mm256_cvtph_ps(_mm_loadu_si128(reinterpret_cast<const __m128i*>(h))));
}

void GemmHalfAvx2(int out, int depth, const std::uint16_t* panels, const float* bias,
                  const Geometry& g, int total, float* y, int ldy, bool accumulate) {
  GemmAvx2Tiles(out, depth, panels, bias, g, total, y, ldy, accumulate);
}

}  // namespace glimpse::internal
#endif  // __x86_64__
