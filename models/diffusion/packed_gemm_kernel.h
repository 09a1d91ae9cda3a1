// The register-tiled kernel behind PackedGemm (packed_gemm.h), shared by the float
// weights' translation unit (packed_gemm.cc) and the half-precision one
// (packed_gemm_half.cc, compiled for AVX2/FMA/F16C), so both run the same multiply-adds
// in the same order: weights rounded to half precision give the same bits whether they
// are stored as floats or as 16-bit values.
//
// Internal: included by those two files only. It uses nothing from the standard library
// but types, because packed_gemm_half.cc is compiled for a wider instruction set than the
// rest of the program, and an inline library function compiled there could be the copy
// the linker keeps for everyone.
#pragma once

#include <cstddef>
#include <cstdint>
#include <type_traits>
#include <utility>

namespace glimpse::internal {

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

// kLanes floats from kLanes IEEE half-precision values (exact: every half is a float).
// Defined in packed_gemm_half.cc, the one file compiled where the conversion exists.
template <int kLanes>
void HalfToFloat(const std::uint16_t* h, float* out);

// Rows [g0, g0 + count), count <= R, of the batch against one panel of 16 outputs, of
// which `width` are real, in R x 16 / kLanes accumulators: 8 or 12 for AVX2 (kLanes 8,
// R 4 or 6), 8 for SSE (4, 2), 4 for AVX-512 (16, 4). Weight is float or std::uint16_t
// (IEEE half, widened to float as it is loaded).
// Each tap is one straight-line loop over its channels, instantiated for the set of
// rows (a bit mask) that read real input there: the accumulators stay in registers.
template <int kLanes, int R, typename Weight>
[[gnu::always_inline]] inline void Tile(const Weight* w, const float* bias,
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
    const int row = g0 + (r < count - 1 ? r : count - 1), sample = row / g.rows;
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
      V wk[kVectors];
      for (int v = 0; v < kVectors; ++v) {
        if constexpr (std::is_same_v<Weight, float>) {
          wk[v] = *reinterpret_cast<const V*>(w + kk * 16 + v * kLanes);
        } else {
          float widened[kLanes];
          HalfToFloat<kLanes>(w + kk * 16 + v * kLanes, widened);
          wk[v] = *reinterpret_cast<const V*>(widened);
        }
      }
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
    // always_inline as the segments are: a lambda left out of line would be compiled
    // for the baseline instruction set, not for the caller's target (5 times slower).
    [&]<unsigned... kMasks>(std::integer_sequence<unsigned, kMasks...>)
        __attribute__((always_inline)) {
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

// Every panel of an [out, depth] weight against rows [0, total) of the batch: panels
// [panel][depth][16] of float or half weights, bias [16 panels].
template <int kLanes, int R, typename Weight>
[[gnu::always_inline]] inline void Gemm(int out, int depth, const Weight* panels,
                                        const float* bias, const Geometry& g, int total,
                                        float* y, int ldy, bool accumulate) {
  for (int panel = 0; panel * 16 < out; ++panel) {
    const int width = out - panel * 16 < 16 ? out - panel * 16 : 16;
    for (int row = 0; row < total; row += R)
      Tile<kLanes, R>(panels + std::size_t(panel) * depth * 16, bias + panel * 16, g, row,
                      total - row < R ? total - row : R, y + panel * 16, ldy, width,
                      accumulate);
  }
}

// The AVX2 tiling of either storage: tiles of 6 rows where there are enough of them (a
// batch), whose 12 accumulators keep both FMA pipes busy through their latency where 4
// rows' 8 cannot; 4 rows otherwise. The same bits either way.
template <typename Weight>
[[gnu::always_inline]] inline void GemmAvx2Tiles(int out, int depth, const Weight* panels,
                                                 const float* bias, const Geometry& g,
                                                 int total, float* y, int ldy,
                                                 bool accumulate) {
  if (total >= 24) return Gemm<8, 6>(out, depth, panels, bias, g, total, y, ldy, accumulate);
  Gemm<8, 4>(out, depth, panels, bias, g, total, y, ldy, accumulate);
}

// The same for half-precision panels on AVX2/FMA/F16C (packed_gemm_half.cc); the
// caller checks that the CPU has them.
void GemmHalfAvx2(int out, int depth, const std::uint16_t* panels, const float* bias,
                  const Geometry& g, int total, float* y, int ldy, bool accumulate);

}  // namespace glimpse::internal
