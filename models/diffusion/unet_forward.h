// The forward pass of the conditional 1-D U-Net (unet_config.h) without LibTorch
// (Eigen for the set-up): eps = network(x, t, c), the noise a DDPM/DDIM sampler
// subtracts. Single-threaded; callers parallelise across trajectories.
//
// x and eps are horizon x action_dim, row-major (x[l * action_dim + a]), and so is
// every signal inside: length x channels. With a few zero rows around each buffer, the
// im2col matrix of a convolution, row l = [x[s l - k/2], ..., x[s l + k/2]], is the
// buffer itself read with row stride s * channels, so each layer is one GEMM against
// its weight reshaped at construction to [out, k * in] and packed in panels of 16
// outputs (packed_gemm.h, which also skips the taps that fall on zero padding).
//
// The conditioning c = [s(t), obs] enters every residual block only through its FiLM
// layer film = W Mish(c) + b, linear in Mish(c) = [Mish(s(t)), Mish(obs)]: the step
// half W_s Mish(s(t)) + b is tabulated for every t at construction, the observation
// half W_o Mish(obs) once per SetCondition. PredictNoise allocates nothing.
//
// With cross-attention, a head's score of memory token j at position l,
// q_l . k_j / sqrt(d_h) = h_l . (W_q^T k_j) / sqrt(d_h) + b_q . k_j / sqrt(d_h), and the
// output W_out o_l = sum_j w_lj (W_out v_j), are linear in h_l and in the softmax
// weights: the vectors W_q^T k_j and W_out v_j are folded per token, for the step token
// tabulated for every t at construction, for the observation tokens once per
// SetCondition. Each block then runs two GEMMs of width heads x (1 + cond_tokens)
// (12 by default) instead of two of b x b, and a softmax that subtracts its maximum.
//
//   UnetForward net(config, weights);   // throws naming a missing or misshapen weight
//   net.SetCondition(obs);              // obs: config.cond_dim floats
//   for (int t = 99; t >= 0; --t) {
//     net.PredictNoise(t, x, eps);      // then the sampler's update of x from eps
//   }
//
// A batch of samples (SetConditions) runs through every layer together: each GEMM reads
// its weights once for the whole batch (packed_gemm.h) where one sample at a time would
// stream them from memory once a sample (15 MB of convolution weights a pass at the
// default size, about an L3 cache). Every sample gets the same bits as alone.
//
// With WeightPrecision::kHalf the convolution weights (every Conv1d and ConvTranspose1d,
// 15 of the default network's 17.5 MB) are rounded to IEEE half precision and, where the
// CPU has F16C, stored as such (packed_gemm.h): the pass reads half the bytes, which
// matters where the weights do not stay in cache between passes, and computes exactly
// what float arithmetic on the rounded weights gives (the tests hold it to LibTorch on
// those weights). Norms, FiLM, attention and biases stay float.
//
// An instance holds scratch buffers, so one thread uses it at a time. Copies share the
// immutable weights and tables and are cheap: make one per thread.
#pragma once

#include <memory>
#include <span>
#include <string_view>
#include <vector>

#include "models/diffusion/float_tensor.h"
#include "models/diffusion/packed_gemm.h"
#include "models/diffusion/unet_config.h"

namespace glimpse {

// How the forward pass stores the convolution weights: as trained (float), or rounded
// to half precision for half the memory traffic.
enum class WeightPrecision { kFloat, kHalf };

// "float" or "half"; throws std::invalid_argument naming the accepted values.
WeightPrecision WeightPrecisionFromName(std::string_view name);
const char* WeightPrecisionName(WeightPrecision precision);

class UnetForward {
 public:
  // Diffusion steps t = 0 .. kNumTrainSteps - 1 that the step table covers.
  static constexpr int kNumTrainSteps = 100;

  // Validates the config and that every parameter named in unet_config.h exists with
  // its shape; throws std::invalid_argument naming the parameter, the expected and the
  // found shape. Parameters not named there are ignored.
  UnetForward(const UnetConfig& config, const TensorMap& weights,
              WeightPrecision precision = WeightPrecision::kFloat);
  UnetForward(const UnetForward& other);
  UnetForward& operator=(const UnetForward& other);
  UnetForward(UnetForward&&) noexcept;
  UnetForward& operator=(UnetForward&&) noexcept;
  ~UnetForward();

  // Fixes the observation conditioning (config.cond_dim floats) of a batch of one for
  // the following PredictNoise calls; throws std::invalid_argument on a wrong length.
  void SetCondition(std::span<const float> observation);

  // The same for a batch of `samples` >= 1: observations holds samples x cond_dim
  // floats, sample after sample. Buffers grow to the largest batch seen.
  void SetConditions(std::span<const float> observations, int samples);
  int samples() const;  // of the current batch (1 before any SetConditions)

  // eps = network(x, t, condition) for every sample of the batch; x and eps are
  // samples x horizon x action_dim floats, each sample row-major (horizon x
  // action_dim), and t an integer step in [0, kNumTrainSteps).
  // Throws std::invalid_argument on a wrong size or step, std::logic_error when
  // cond_dim > 0 and SetCondition was never called. Deterministic: the same inputs give
  // the same bits on one machine (a CPU without AVX2/FMA rounds differently).
  void PredictNoise(int t, std::span<const float> x, std::span<float> eps);

  const UnetConfig& config() const;
  WeightPrecision precision() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace glimpse
