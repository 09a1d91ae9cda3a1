#include "models/diffusion/noise_schedule.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numbers>
#include <stdexcept>

namespace glimpse {
namespace {

double CosineAlphaBar(double s, int num_steps) {
  const double c = std::cos((s / num_steps + 0.008) / 1.008 * std::numbers::pi / 2.0);
  return c * c;
}

float Clip(double v) { return static_cast<float>(std::clamp(v, -1.0, 1.0)); }

}  // namespace

NoiseSchedule::NoiseSchedule(int num_steps) {
  if (num_steps < 2)
    throw std::invalid_argument("num_steps = " + std::to_string(num_steps) + "; must be >= 2");
  double product = 1.0;
  for (int t = 0; t < num_steps; ++t) {
    const double b =
        std::min(1.0 - CosineAlphaBar(t + 1, num_steps) / CosineAlphaBar(t, num_steps), 0.999);
    beta_.push_back(b);
    product *= 1.0 - b;
    alpha_bar_.push_back(product);
  }
}

void NoiseSchedule::AddNoise(int t, std::span<const float> x0, std::span<const float> eps,
                             std::span<float> xt) const {
  const double a = std::sqrt(alpha_bar(t)), b = std::sqrt(1.0 - alpha_bar(t));
  for (size_t i = 0; i < xt.size(); ++i) xt[i] = static_cast<float>(a * x0[i] + b * eps[i]);
}

void NoiseSchedule::Apply(const SamplerStep& step, std::span<const float> eps,
                          std::span<float> x, std::span<const float> normals,
                          double eta) const {
  const int t = step.t;
  const double abar_t = alpha_bar(t), abar_s = alpha_bar(step.s);
  const double sqrt_abar = std::sqrt(abar_t), sqrt_one_minus = std::sqrt(1.0 - abar_t);
  if (step.kind == SamplerStepKind::kDdpm) {
    // The DDPM posterior q(x_{t-1} | x_t, x0_hat); s is t - 1 here.
    const double abar_prev = alpha_bar(t - 1);
    const double c0 = std::sqrt(abar_prev) * beta(t) / (1.0 - abar_t);
    const double c1 = std::sqrt(alpha(t)) * (1.0 - abar_prev) / (1.0 - abar_t);
    const double sigma =
        t > 0 ? std::sqrt(std::max(beta(t) * (1.0 - abar_prev) / (1.0 - abar_t), 1e-20)) : 0.0;
    for (size_t i = 0; i < x.size(); ++i) {
      const double x0 = Clip((x[i] - sqrt_one_minus * eps[i]) / sqrt_abar);
      double next = c0 * x0 + c1 * x[i];
      if (sigma > 0.0) next += sigma * normals[i];
      x[i] = static_cast<float>(next);
    }
    return;
  }
  const double sigma = eta * std::sqrt((1.0 - abar_s) / (1.0 - abar_t)) *
                       std::sqrt(std::max(1.0 - abar_t / abar_s, 0.0));
  const double direction = std::sqrt(std::max(1.0 - abar_s - sigma * sigma, 0.0));
  for (size_t i = 0; i < x.size(); ++i) {
    const double x0 = Clip((x[i] - sqrt_one_minus * eps[i]) / sqrt_abar);
    double next = std::sqrt(abar_s) * x0 + direction * eps[i];
    if (sigma > 0.0) next += sigma * normals[i];
    x[i] = static_cast<float>(next);
  }
}

std::vector<SamplerStep> DdpmPlan(const NoiseSchedule& schedule) {
  std::vector<SamplerStep> plan;
  for (int t = schedule.num_steps() - 1; t >= 0; --t)
    plan.push_back({t, t - 1, SamplerStepKind::kDdpm});
  return plan;
}

std::vector<SamplerStep> DdimPlan(const NoiseSchedule& schedule, int steps) {
  const int n = schedule.num_steps();
  // One step would start, and end, at t = 0: the clipped starting noise, not a sample.
  if (steps < 2 || steps > n)
    throw std::invalid_argument("DDIM steps = " + std::to_string(steps) + "; must be in [2, " +
                                std::to_string(n) + "]");
  // Step i of K at floor(i n / K): "leading" spacing (10 steps: 90, 80, ..., 0) where K
  // divides n, and for any other K still starting within n / K of the top. The integer
  // ratio n / K used before started ddim-51 at t = 50, half way down the schedule.
  std::vector<SamplerStep> plan;
  auto at = [&](int i) { return i < 0 ? -1 : static_cast<int>(int64_t{i} * n / steps); };
  for (int i = steps - 1; i >= 0; --i) plan.push_back({at(i), at(i - 1), SamplerStepKind::kDdim});
  return plan;
}

std::vector<SamplerStep> HybridPlan(const NoiseSchedule& schedule, int ddim_steps,
                                    int ddpm_steps) {
  const int n = schedule.num_steps();
  if (ddpm_steps < 1 || ddim_steps < 1 || ddim_steps + ddpm_steps > n)
    throw std::invalid_argument("hybrid sampler " + std::to_string(ddim_steps) + " + " +
                                std::to_string(ddpm_steps) + " steps; both must be >= 1 and sum to <= " +
                                std::to_string(n));
  // DDIM jumps spread evenly over [ddpm_steps - 1, n - 1], rounded to integers.
  std::vector<SamplerStep> plan;
  const double from = n - 1, to = ddpm_steps - 1;
  for (int j = 0; j < ddim_steps; ++j) {
    const int t = static_cast<int>(std::lround(from - (from - to) * j / ddim_steps));
    const int s = static_cast<int>(std::lround(from - (from - to) * (j + 1) / ddim_steps));
    plan.push_back({t, s, SamplerStepKind::kDdim});
  }
  for (int t = ddpm_steps - 1; t >= 0; --t) plan.push_back({t, t - 1, SamplerStepKind::kDdpm});
  return plan;
}

std::vector<SamplerStep> PlanFromName(const NoiseSchedule& schedule, const std::string& name) {
  // Positive integers separated by '-' after a known prefix; anything else is unknown.
  auto numbers = [](const std::string& text) {
    std::vector<int> out;
    size_t begin = 0;
    while (begin <= text.size()) {
      const size_t end = std::min(text.find('-', begin), text.size());
      const std::string part = text.substr(begin, end - begin);
      if (part.empty() || part.size() > 6 ||
          part.find_first_not_of("0123456789") != std::string::npos)
        return std::vector<int>{};
      out.push_back(std::stoi(part));
      begin = end + 1;
    }
    return out;
  };
  if (name == "ddpm") return DdpmPlan(schedule);
  if (name == "hybrid") return HybridPlan(schedule, 10, 10);
  if (name.rfind("ddim-", 0) == 0) {
    const std::vector<int> k = numbers(name.substr(5));
    if (k.size() == 1) return DdimPlan(schedule, k[0]);
  }
  if (name.rfind("hybrid-", 0) == 0) {
    const std::vector<int> k = numbers(name.substr(7));
    if (k.size() == 2) return HybridPlan(schedule, k[0], k[1]);
  }
  throw std::invalid_argument("sampler '" + name +
                              "' is unknown; use ddpm, ddim-K, hybrid or hybrid-K-M");
}

}  // namespace glimpse
