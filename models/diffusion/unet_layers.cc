#include "models/diffusion/unet_layers.h"

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdint>

#include "models/diffusion/packed_gemm.h"

namespace glimpse {
namespace internal {
namespace {

using RowMatrixXf = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

constexpr float kGroupNormEpsilon = 1e-5f;   // PyTorch's GroupNorm default
constexpr float kSoftplusThreshold = 20.0f;  // PyTorch's softplus returns x above it

// Eight floats; aligned(4) so that loads and stores need no alignment. GCC's
// vector types alias their element type, so a float* may be read through them.
typedef float V8 __attribute__((vector_size(32), aligned(4)));
typedef int32_t I8 __attribute__((vector_size(32), aligned(4)));

// Mish of x[0, 8) in place. e^x as Cephes' expf: 2^n e^r with |r| <= ln2 / 2, n rounded
// by the 1.5 * 2^23 trick; x is clamped to [-87, 20], so 2^n stays a normal float.
[[gnu::always_inline]] inline void Mish8(float* x) {
  V8& out = *reinterpret_cast<V8*>(x);
  const V8 v = out;
  const V8 zero = {}, big = zero + kSoftplusThreshold, small = zero - 87.0f;
  const V8 c = v > big ? big : (v < small ? small : v);
  const V8 n = (c * 1.44269504088896341f + 12582912.0f) - 12582912.0f;
  const V8 r = c - n * 0.693359375f - n * -2.12194440e-4f;
  V8 p = 1.9875691500e-4f * r + 1.3981999507e-3f;
  p = p * r + 8.3334519073e-3f;
  p = p * r + 4.1665795894e-2f;
  p = p * r + 1.6666665459e-1f;
  p = p * r + 5.0000001201e-1f;
  const V8 e =
      (p * r * r + r + 1.0f) * (V8)((__builtin_convertvector(n, I8) + 127) << 23);
  const V8 m = e * (e + 2.0f);  // tanh(log1p(e)) = m / (m + 2) with m = e (e + 2)
  out = v > big ? v : v * m / (m + 2.0f);
}

[[gnu::always_inline]] inline void MishAll(float* x, size_t size) {
  size_t i = 0;
  for (; i + 8 <= size; i += 8) Mish8(x + i);
  float tail[8] = {};
  std::copy(x + i, x + size, tail);
  Mish8(tail);
  std::copy(tail, tail + (size - i), x + i);
}

#if defined(__x86_64__)
__attribute__((target("avx2,fma"))) void MishAvx2(float* x, size_t size) {
  MishAll(x, size);
}
#endif

}  // namespace

void Mish(std::span<float> x) {
#if defined(__x86_64__)
  if (CpuHasAvx2Fma()) return MishAvx2(x.data(), x.size());
#endif
  MishAll(x.data(), x.size());
}

void SinusoidalEmbedding(int t, std::span<float> out) {
  const size_t half = out.size() / 2;
  const double rate = std::log(10000.0) / static_cast<double>(half - 1);
  for (size_t k = 0; k < half; ++k) {
    const double angle = t * std::exp(-static_cast<double>(k) * rate);
    out[k] = static_cast<float>(std::sin(angle));
    out[half + k] = static_cast<float>(std::cos(angle));
  }
}

void GroupNorm(int groups, int length, std::span<const float> gamma,
               std::span<const float> beta, std::span<float> x) {
  const int channels = static_cast<int>(gamma.size()), per_group = channels / groups;
  for (int g = 0; g < groups; ++g) {
    const Eigen::Map<const RowMatrixXf, 0, Eigen::OuterStride<>> block(
        x.data() + g * per_group, length, per_group, Eigen::OuterStride<>(channels));
    const float mean = block.mean();
    const float variance = (block.array() - mean).square().mean();  // no cancellation
    const float inv_std = 1.0f / std::sqrt(variance + kGroupNormEpsilon);
    for (int l = 0; l < length; ++l) {
      float* row = x.data() + l * channels;
      for (int c = g * per_group; c < (g + 1) * per_group; ++c)
        row[c] = (row[c] - mean) * (gamma[c] * inv_std) + beta[c];
    }
  }
}

}  // namespace internal
}  // namespace glimpse
