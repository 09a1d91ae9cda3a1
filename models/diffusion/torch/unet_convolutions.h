// Two of the U-Net's convolutions computed as the same maths in a faster order for
// the shapes a training step gives them (batch 256, lengths 16, 8 and 4 on one or two
// cores). Weights and outputs are the LibTorch modules' own; only the schedule of the
// arithmetic differs, so results agree with the modules' to float rounding.
//
//   torch::Tensor y = SameConv1d(conv, x);   // as conv(x), conv same-padded, stride 1
//   torch::Tensor u = Upsample2x(up, h);     // as up(h), ConvTranspose1d(k 4, s 2, p 1)
//
// Why (oneDNN's own log, `ONEDNN_VERBOSE=1`, on an AVX2 machine): at length 4 the
// weight gradient of a 256 x 256 x 5 convolution took 12.2 ms against 6.0 ms for its
// forward pass, because oneDNN reduces over only batch x 4 positions per call; as one
// matrix product of [out, batch x length] by [batch x length, in x kernel], split
// into two fixed halves, it takes 8 ms. And LibTorch runs ConvTranspose1d through
// its unblocked `slow_conv_transpose` path (20 ms forward and backward at 128
// channels, length 4), where the same map as two stride-1 convolutions of kernel 2,
// one per output parity, takes 10 ms.
#pragma once

#include <torch/torch.h>

namespace glimpse {

// Lengths up to this take the matrix-product weight gradient; at 8 and 16 oneDNN's own
// is as fast or faster.
inline constexpr int64_t kGemmWeightGradientMaxLength = 4;

// conv(x) for a Conv1d with padding kernel / 2, stride 1, dilation 1 and one group:
// x [B, in, L] -> [B, out, L]. Its forward pass and input gradient are LibTorch's;
// its weight gradient is a matrix product when L <= kGemmWeightGradientMaxLength and
// the kernel is wider than 1. The product is split into two fixed column halves, so
// its bits do not depend on the thread count. Throws std::invalid_argument for a
// module of other options.
torch::Tensor SameConv1d(torch::nn::Conv1d& conv, const torch::Tensor& x);

// up(x) for a ConvTranspose1d of kernel 4, stride 2, padding 1 (and no output
// padding, dilation or groups): x [B, in, L] -> [B, out, 2 L], as
//   y[2m]   = W[:, :, 1]^T x[m] + W[:, :, 3]^T x[m - 1] + b
//   y[2m+1] = W[:, :, 2]^T x[m] + W[:, :, 0]^T x[m + 1] + b
// (x zero outside [0, L)), two stride-1 convolutions interleaved. Autograd
// differentiates it as it is. Throws std::invalid_argument for a module of other
// options.
torch::Tensor Upsample2x(torch::nn::ConvTranspose1d& up, const torch::Tensor& x);

}  // namespace glimpse
