#include "models/diffusion/packed_gemm.h"

#include <algorithm>
#include <climits>
#include <cstddef>
#include <utility>

namespace glimpse::internal {
namespace {

// Where one call's rows read: output row l, tap j is x + (stride l - pad + j) channels,
// valid when that input row is in [0, length). A plain GEMM is one tap of depth floats.
// A batch stacks `samples` such problems of `rows` output rows each, sample b reading
// x + b x_sample and writing y + b y_sample; tiles run over all samples' rows, so a
// panel of weights is read from memory once for the whole batch.
struct Geometry {
  const float* x;
  int ldx, channels, taps, stride, pad, length;
  int rows;  // output rows per sample
  std::ptrdiff_t x_sample, y_sample;
};

// Rows [g0, g0 + count), count <= R, of the batch against one panel of 16 outputs, of
// which `width` are real, in R x 16 / kLanes accumulators: 8 or 12 for AVX2 (kLanes 8,
// R 4 or 6), 8 for SSE (4, 2), 4 for AVX-512 (16, 4).
// Each tap is one straight-line loop over its channels, instantiated for the set of
// rows (a bit mask) that read real input there: the accumulators stay in registers.
template <int kLanes, int R>
[[gnu::always_inline]] inline void Tile(const float* w, const float* bias,
                                        const Geometry& g, int g0, int count, float* y,
                                        int ldy, int width, bool accumulate) {
  // Declared here, not passed as a template argument, which would drop the alignment
  // (aligned(4): loads and stores need no alignment; GCC's vector types alias floats).
  typedef float V __attribute__((vector_size(4 * kLanes), aligned(4)));
  constexpr int kVectors = 16 / kLanes;
  const float* xr[R];
  float* yr[R];
  int local[R];  // each row's index within its sample
  V acc[R][kVectors];
  for (int r = 0; r < R; ++r) {
    // Rows past `count` repeat the last one, so no pointer leaves the caller's buffer.
    const int row = g0 + std::min(r, count - 1), sample = row / g.rows;
    local[r] = row - sample * g.rows;
    // The window start, dereferenced only at taps valid for row r.
    const std::ptrdiff_t start = sample * g.x_sample + std::ptrdiff_t(local[r]) * g.ldx -
                                 std::ptrdiff_t(g.pad) * g.channels;
    xr[r] = g.x + start;
    yr[r] = y + sample * g.y_sample + std::ptrdiff_t(local[r]) * ldy;
    for (int v = 0; v < kVectors; ++v)
      acc[r][v] = *reinterpret_cast<const V*>(bias + v * kLanes);
  }
  auto segment = [&]<unsigned kMask>(int begin, int end) __attribute__((always_inline)) {
    for (int kk = begin; kk < end; ++kk) {
      const V* wk = reinterpret_cast<const V*>(w + kk * 16);
      for (int r = 0; r < R; ++r)
        if (kMask >> r & 1u)
          for (int v = 0; v < kVectors; ++v) acc[r][v] += xr[r][kk] * wk[v];
    }
  };
  for (int j = 0; j < g.taps; ++j) {
    unsigned mask = 0;
    for (int r = 0; r < count; ++r) {
      const int row = local[r] * g.stride - g.pad + j;
      if (row >= 0 && row < g.length) mask |= 1u << r;
    }
    const int begin = j * g.channels, end = begin + g.channels;
    [&]<unsigned... kMasks>(std::integer_sequence<unsigned, kMasks...>) {
      ((mask == kMasks ? segment.template operator()<kMasks>(begin, end) : void()), ...);
    }(std::make_integer_sequence<unsigned, (1u << R)>{});
  }
  for (int r = 0; r < count; ++r) {
    float out[16], *row = yr[r];
    for (int v = 0; v < kVectors; ++v)
      *reinterpret_cast<V*>(out + v * kLanes) = acc[r][v];
    for (int o = 0; o < width; ++o) row[o] = (accumulate ? row[o] : 0.0f) + out[o];
  }
}

template <int kLanes, int R>
[[gnu::always_inline]] inline void Gemm(const PackedGemm& p, const Geometry& g,
                                        int total, float* y, int ldy, bool accumulate) {
  for (int panel = 0; panel * 16 < p.out; ++panel)
    for (int row = 0; row < total; row += R)
      Tile<kLanes, R>(p.panels.data() + size_t(panel) * p.depth * 16,
                      p.bias.data() + panel * 16, g, row, std::min(R, total - row),
                      y + panel * 16, ldy, std::min(16, p.out - panel * 16), accumulate);
}

#if defined(__x86_64__)
// One 16-float vector a row: the same multiply-adds in the same order as AVX2 (the same
// bits), with fewer loads and instructions; about 8% faster where the CPU has it.
__attribute__((target("avx512f,fma"))) void GemmAvx512(const PackedGemm& p,
                                                       const Geometry& g, int rows,
                                                       float* y, int ldy,
                                                       bool accumulate) {
  Gemm<16, 4>(p, g, rows, y, ldy, accumulate);
}
// Tiles of 6 rows where there are enough of them (a batch): 12 accumulators keep both
// FMA pipes busy through their latency, where 4 rows' 8 cannot. The same bits.
__attribute__((target("avx2,fma"))) void GemmAvx2(const PackedGemm& p, const Geometry& g,
                                                  int rows, float* y, int ldy,
                                                  bool accumulate) {
  if (rows >= 24) return Gemm<8, 6>(p, g, rows, y, ldy, accumulate);
  Gemm<8, 4>(p, g, rows, y, ldy, accumulate);
}
#endif

void Run(const PackedGemm& p, const Geometry& g, int samples, float* y, int ldy,
         bool accumulate) {
  if (g.rows <= 0 || samples <= 0) return;
  const int rows = g.rows * samples;
#if defined(__x86_64__)
  static const bool avx512 =
      (__builtin_cpu_init(), __builtin_cpu_supports("avx512f")) && CpuHasAvx2Fma();
  if (avx512) return GemmAvx512(p, g, rows, y, ldy, accumulate);
  if (CpuHasAvx2Fma()) return GemmAvx2(p, g, rows, y, ldy, accumulate);
#endif
  Gemm<4, 2>(p, g, rows, y, ldy, accumulate);
}

// W[o, kk] = weight(o, kk), packed.
template <typename F>
PackedGemm Pack(int out, int depth, std::span<const float> b, F weight) {
  const size_t panels = (out + 15) / 16;
  PackedGemm g{out, depth, std::vector<float>(panels * depth * 16),
               std::vector<float>(panels * 16)};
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
