// DDPM noise schedule and the samplers that run it backwards (Ho et al. 2020; Song et
// al. 2021 for DDIM; Nichol & Dhariwal 2021 for the squared-cosine schedule).
//
// Forward process over T steps: x_t = sqrt(abar_t) x_0 + sqrt(1 - abar_t) eps, with
//   abar(s) = cos(((s / T) + 0.008) / 1.008 * pi / 2)^2,
//   beta_t  = min(1 - abar(t + 1) / abar(t), 0.999),  alpha_t = 1 - beta_t,
//   abar_t  = prod_{i <= t} alpha_i                         (t = 0 .. T-1).
// The network predicts eps; every sampler step forms x0_hat = (x_t - sqrt(1 - abar_t)
// eps) / sqrt(abar_t), clipped to [-1, 1] (actions are normalised to that box), then
//   DDPM:  x_{t-1} = c0 x0_hat + c1 x_t + sigma_t z,  c0 = sqrt(abar_{t-1}) beta_t / (1 -
//          abar_t), c1 = sqrt(alpha_t) (1 - abar_{t-1}) / (1 - abar_t), sigma_t^2 = beta_t
//          (1 - abar_{t-1}) / (1 - abar_t) (no noise at t = 0),
//   DDIM:  x_s = sqrt(abar_s) x0_hat + sqrt(1 - abar_s - sigma^2) eps + sigma z for a jump
//          t -> s < t, sigma = eta sqrt((1 - abar_s)/(1 - abar_t)) sqrt(1 - abar_t/abar_s);
//          eta = 0 is deterministic.
// with abar_{-1} = 1. Samplers are plans, lists of (t, s, kind) steps:
//   DDPM-100: every t from 99 to 0.  DDIM-k (k >= 2): step i of k at floor(i T / k), for
//   i from k-1 down to 0, each jumping to the next (the last to s = -1).
//   Hybrid (the paper's real-time sampler): k DDIM jumps from T-1 down to m-1, then m
//   DDPM steps m-1 .. 0 (10 + 10 by default).
//
//   NoiseSchedule schedule(100);
//   for (const SamplerStep& step : HybridPlan(schedule, 10, 10)) {
//     net.PredictNoise(step.t, x, eps);
//     schedule.Apply(step, eps, x, normal_draws);
//   }
#pragma once

#include <span>
#include <string>
#include <vector>

namespace glimpse {

enum class SamplerStepKind { kDdpm, kDdim };

struct SamplerStep {
  int t = 0;       // current diffusion step
  int s = -1;      // step after this one (-1: the clean sample)
  SamplerStepKind kind = SamplerStepKind::kDdpm;
};

class NoiseSchedule {
 public:
  explicit NoiseSchedule(int num_steps = 100);

  int num_steps() const { return static_cast<int>(beta_.size()); }
  double beta(int t) const { return beta_[t]; }
  double alpha(int t) const { return 1.0 - beta_[t]; }
  // abar_t, with abar_{-1} = 1.
  double alpha_bar(int t) const { return t < 0 ? 1.0 : alpha_bar_[t]; }

  // x_t from a clean x0 and noise eps (training).
  void AddNoise(int t, std::span<const float> x0, std::span<const float> eps,
                std::span<float> xt) const;

  // One sampler step in place on x. `normals` holds x.size() standard normal draws; it
  // is read only when the step is stochastic (DDPM with t > 0, DDIM with eta > 0).
  void Apply(const SamplerStep& step, std::span<const float> eps, std::span<float> x,
             std::span<const float> normals, double eta = 0.0) const;

 private:
  std::vector<double> beta_, alpha_bar_;
};

std::vector<SamplerStep> DdpmPlan(const NoiseSchedule& schedule);
std::vector<SamplerStep> DdimPlan(const NoiseSchedule& schedule, int steps);
std::vector<SamplerStep> HybridPlan(const NoiseSchedule& schedule, int ddim_steps,
                                    int ddpm_steps);

// "ddpm", "ddim-K" (K steps) or "hybrid" (10 + 10), "hybrid-K-M"; throws
// std::invalid_argument naming the text otherwise.
std::vector<SamplerStep> PlanFromName(const NoiseSchedule& schedule, const std::string& name);

}  // namespace glimpse
