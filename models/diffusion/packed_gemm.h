// The one matrix kernel of the U-Net forward pass (unet_forward.h): y = x W^T + b for a
// weight W [out, depth] packed at construction in panels of 16 outputs, in tiles of 4
// rows x 16 outputs held in registers: AVX-512 or AVX2/FMA where the CPU has them (the
// same bits either way), SSE otherwise.
//
// RoundToHalf rounds the weights (not the bias) to IEEE half precision and, where the
// CPU has F16C, keeps them as 16-bit values, widened to float as the kernel loads them:
// the same multiply-adds on the rounded weights, at half the memory traffic. At batch 1
// the U-Net's pass streams 15 MB of weights, more than a shared L3 keeps, and there the
// traffic, not the arithmetic, sets the time (benchmarks/results/diffusion_policy.md).
//
// A convolution over a signal x [length, channels] (row-major) is the same GEMM: with W
// reshaped to [out, taps x channels] (tap-major, PackConv1d), output row l is the dot
// product of W with the window of input rows s l - pad .. s l - pad + taps - 1, which is
// the signal itself read with row stride s x channels. Window taps that fall outside
// [0, length) are the convolution's zero padding: ApplyWindow skips them (they would add
// exact zeros, so skipping changes no bit) and never reads there. In the default network
// most multiply-adds are at length 4 with kernel 5, where 30% of the taps are padding.
//
//   PackedGemm conv = PackConv1d(w, b, in, k);                // w [out, in, k]
//   conv.ApplyWindow(x, {.channels = in, .stride = 1, .pad = k / 2, .length = L},
//                    L, y, out);                               // y [L, out]
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

namespace glimpse::internal {

// `samples` independent problems of the same shape, sample b reading x + b x_stride and
// writing y + b y_stride (floats). Tiles run over the rows of all samples, so the
// weights are read from memory once for the whole batch, where separate calls would
// stream them once a sample; each output row gets the same bits either way.
struct GemmBatch {
  int samples = 1;
  std::ptrdiff_t x_stride = 0, y_stride = 0;
};

struct PackedGemm {
  static constexpr int kPanel = 16;
  int out = 0;
  int depth = 0;
  std::vector<float> panels;  // [panel][kk][16]: W[16 panel + o, kk], zero past out
  std::vector<float> bias;    // [16 panels], zero past out
  // The panels' IEEE half-precision bits after RoundToHalf on a CPU with F16C; panels
  // is then empty.
  std::vector<std::uint16_t> half_panels;

  // Rounds every weight to the nearest IEEE half (ties to even), stored as halves where
  // CpuHasHalfKernel() and as the same values in float elsewhere: either way the outputs
  // are those of the rounded weights, with the same bits on one CPU. Throws
  // std::invalid_argument on a finite weight beyond half's range (65504).
  void RoundToHalf();

  // W[o, kk] in the float panels, for a weight that changes after packing (the cross-
  // attention's memory terms: unet_forward.cc); not after RoundToHalf.
  float& at(int o, int kk) {
    return panels[(size_t(o / kPanel) * depth + kk) * kPanel + o % kPanel];
  }

  // The input rows that output row l reads: taps j = 0 .. depth / channels - 1 at input
  // row stride l - pad + j, each `channels` floats; those outside [0, length) are zero.
  struct Window {
    int channels = 0;  // > 0, divides depth
    int stride = 1;    // > 0
    int pad = 0;       // >= 0
    int length = 0;    // input rows
  };

  using Batch = GemmBatch;

  // y[l ldy + o] = b[o] + sum_kk x[l ldx + kk] W[o, kk] for l < rows, o < out; with
  // accumulate, adds that to y instead. x rows may overlap (ldx < depth).
  void Apply(const float* x, int ldx, int rows, float* y, int ldy, bool accumulate = false,
             const Batch& batch = {}) const;

  // The same with row l's input at x + (stride l - pad) channels, its taps outside the
  // window's length taken as zero without reading them; x points at input row 0.
  void ApplyWindow(const float* x, const Window& window, int rows, float* y, int ldy,
                   bool accumulate = false, const Batch& batch = {}) const;
};

// Conv1d weight w [out, in, k] as W[o, j in + i] = w[o, i, j]: then output l of a
// convolution with stride s and zero padding k/2 is row l of ApplyWindow over x [L, in]
// with Window{in, s, k/2, L}.
PackedGemm PackConv1d(std::span<const float> w, std::span<const float> b, int in, int k);

// One phase of ConvTranspose1d(in, out, 4, stride 2, padding 1), weight w [in, out, 4]:
// y[2p] = b + w_3 x[p - 1] + w_1 x[p] (phase 0: Window{in, 1, 1, L}) and
// y[2p + 1] = b + w_2 x[p] + w_0 x[p + 1] (phase 1: Window{in, 1, 0, L}), w_j = w[:, :, j].
PackedGemm PackUpsample(std::span<const float> w, std::span<const float> b, int in,
                        int out, int phase);

// Whether this CPU runs the AVX2/FMA kernels (decided once per process).
bool CpuHasAvx2Fma();
// Whether it also has F16C, which the half-precision weights' kernel needs.
bool CpuHasHalfKernel();

}  // namespace glimpse::internal
