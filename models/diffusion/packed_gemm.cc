#include "models/diffusion/packed_gemm.h"

#include "models/diffusion/packed_gemm_kernel.h"

#include <algorithm>
#include <bit>
#include <climits>
#include <cmath>
#include <cstddef>
#include <stdexcept>
#include <string>
#include <utility>

namespace glimpse::internal {
namespace {

#if defined(__x86_64__)
// One 16-float vector a row: the same multiply-adds in the same order as AVX2 (the same
// bits), with fewer loads and instructions; about 8% faster where the CPU has it.
__attribute__((target("avx512f,fma"))) void GemmAvx512(const PackedGemm& p,
                                                       const Geometry& g, int rows,
                                                       float* y, int ldy,
                                                       bool accumulate) {
  Gemm<16, 4>(p.out, p.depth, p.panels.data(), p.bias.data(), g, rows, y, ldy, accumulate);
}
__attribute__((target("avx2,fma"))) void GemmAvx2(const PackedGemm& p, const Geometry& g,
                                                  int rows, float* y, int ldy,
                                                  bool accumulate) {
  GemmAvx2Tiles(p.out, p.depth, p.panels.data(), p.bias.data(), g, rows, y, ldy, accumulate);
}
#endif

void Run(const PackedGemm& p, const Geometry& g, int samples, float* y, int ldy,
         bool accumulate) {
  if (g.rows <= 0 || samples <= 0) return;
  const int rows = g.rows * samples;
#if defined(__x86_64__)
  static const bool avx512 =
      (__builtin_cpu_init(), __builtin_cpu_supports("avx512f")) && CpuHasAvx2Fma();
  if (!p.half_panels.empty())  // only where CpuHasHalfKernel(): RoundToHalf
    return GemmHalfAvx2(p.out, p.depth, p.half_panels.data(), p.bias.data(), g, rows, y,
                        ldy, accumulate);
  if (avx512) return GemmAvx512(p, g, rows, y, ldy, accumulate);
  if (CpuHasAvx2Fma()) return GemmAvx2(p, g, rows, y, ldy, accumulate);
#endif
  Gemm<4, 2>(p.out, p.depth, p.panels.data(), p.bias.data(), g, rows, y, ldy, accumulate);
}

// W[o, kk] = weight(o, kk), packed.
template <typename F>
PackedGemm Pack(int out, int depth, std::span<const float> b, F weight) {
  const size_t panels = (out + 15) / 16;
  PackedGemm g{out, depth, std::vector<float>(panels * depth * 16),
               std::vector<float>(panels * 16), {}};
  std::copy(b.begin(), b.end(), g.bias.begin());
  for (int o = 0; o < out; ++o)
    for (int kk = 0; kk < depth; ++kk)
      g.panels[(size_t(o / 16) * depth + kk) * 16 + o % 16] = weight(o, kk);
  return g;
}

}  // namespace

bool CpuHasAvx2Fma() {
#if defined(__x86_64__)
  static const bool has = (__builtin_cpu_init(), __builtin_cpu_supports("avx2") &&
                                                     __builtin_cpu_supports("fma"));
  return has;
#else
  return false;
#endif
}

bool CpuHasHalfKernel() {
#if defined(__x86_64__)
  static const bool has = CpuHasAvx2Fma() && __builtin_cpu_supports("f16c");
  return has;
#else
  return false;
#endif
}

void PackedGemm::RoundToHalf() {
  if (panels.empty()) return;  // already halves (or no weights)
  constexpr float kHalfMax = 65504.0f;
  for (const float w : panels)
    if (std::isfinite(w) && std::fabs(w) > kHalfMax)
      throw std::invalid_argument("half-precision weights: a weight of " + std::to_string(w) +
                                  " is beyond half precision's largest value, 65504; use "
                                  "float weights");
  if (CpuHasHalfKernel()) {
    half_panels.resize(panels.size());
    for (size_t i = 0; i < panels.size(); ++i)
      half_panels[i] = std::bit_cast<std::uint16_t>(static_cast<_Float16>(panels[i]));
    panels = {};
  } else {
    for (float& w : panels) w = static_cast<float>(static_cast<_Float16>(w));
  }
}

void PackedGemm::Apply(const float* x, int ldx, int rows, float* y, int ldy,
                       bool accumulate, const Batch& batch) const {
  Run(*this, {x, ldx, depth, 1, 0, 0, INT_MAX, rows, batch.x_stride, batch.y_stride},
      batch.samples, y, ldy, accumulate);
}

void PackedGemm::ApplyWindow(const float* x, const Window& window, int rows, float* y,
                             int ldy, bool accumulate, const Batch& batch) const {
  Run(*this,
      {x, window.stride * window.channels, window.channels, depth / window.channels,
       window.stride, window.pad, window.length, rows, batch.x_stride, batch.y_stride},
      batch.samples, y, ldy, accumulate);
}

PackedGemm PackConv1d(std::span<const float> w, std::span<const float> b, int in, int k) {
  return Pack(static_cast<int>(b.size()), in * k, b,
              [&](int o, int kk) { return w[(size_t(o) * in + kk % in) * k + kk / in]; });
}

PackedGemm PackUpsample(std::span<const float> w, std::span<const float> b, int in,
                        int out, int phase) {
  // Taps on the window's rows 0 and 1: phase 0 (even outputs) 3, 1; phase 1: 2, 0.
  const int taps[2][2] = {{3, 1}, {2, 0}};
  return Pack(out, 2 * in, b, [&](int o, int kk) {
    return w[(size_t(kk % in) * out + o) * 4 + taps[phase][kk / in]];
  });
}

}  // namespace glimpse::internal
