// The elementwise layers of the U-Net forward pass (unet_forward.h), written to give
// PyTorch's values: Mish, the sinusoidal step embedding and GroupNorm. Signals are
// length x channels, row-major.
#pragma once

#include <span>

namespace glimpse {
namespace internal {

// Mish(x) = x tanh(softplus(x)) in place, in the one-exp form x n / (n + 2) with
// n = e^x (e^x + 2); x itself above 20, where PyTorch's softplus returns x.
void Mish(std::span<float> x);

// Chi et al.'s sinusoidal step embedding: out = [sin(t f_k), cos(t f_k)], k < half,
// f_k = exp(-k log(10000) / (half - 1)), half = out.size() / 2.
void SinusoidalEmbedding(int t, std::span<float> out);

// GroupNorm(groups, C = gamma.size(), eps = 1e-5) of x [length, C] in place: each
// group of C / groups consecutive channels is normalised by its mean and biased
// variance over (channels in group x length), then scaled by gamma[c], shifted by
// beta[c].
void GroupNorm(int groups, int length, std::span<const float> gamma,
               std::span<const float> beta, std::span<float> x);

}  // namespace internal
}  // namespace glimpse
