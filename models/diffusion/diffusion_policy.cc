#include "models/diffusion/diffusion_policy.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

namespace glimpse {
namespace {

DiffusionModel Validated(DiffusionModel model, int executed_actions) {
  if (executed_actions != 0) model.policy.executed_actions = executed_actions;
  std::string why;
  if (!model.IsValid(&why)) throw std::invalid_argument("diffusion model: " + why);
  if (model.policy.diffusion_steps != UnetForward::kNumTrainSteps)
    throw std::invalid_argument("diffusion model: diffusion_steps = " +
                                std::to_string(model.policy.diffusion_steps) +
                                "; the forward pass supports " +
                                std::to_string(UnetForward::kNumTrainSteps));
  return model;
}

}  // namespace

DiffusionPolicy::DiffusionPolicy(DiffusionModel model, const std::string& sampler,
                                 int executed_actions, double temperature, int samples,
                                 Consensus consensus, WeightPrecision precision)
    : model_(std::make_shared<const DiffusionModel>(
          Validated(std::move(model), executed_actions))),
      schedule_(model_->policy.diffusion_steps),
      plan_(PlanFromName(schedule_, sampler.empty() ? model_->policy.sampler : sampler)),
      temperature_(static_cast<float>(temperature)),
      samples_(samples),
      consensus_(consensus),
      net_(model_->unet, model_->weights, precision),
      cond_(model_->unet.cond_dim),
      eps_(ActionsSize()),
      scaled_(ActionsSize()) {
  if (!(std::isfinite(temperature) && temperature >= 0.0))
    throw std::invalid_argument("diffusion policy: temperature = " + std::to_string(temperature) +
                                "; must be finite and >= 0");
  if (samples < 1)
    throw std::invalid_argument("diffusion policy: samples = " + std::to_string(samples) +
                                "; must be >= 1");
}

void DiffusionPolicy::Plan(std::span<const ObservationFrame> history,
                           std::span<const float> normals, std::span<float> actions) {
  const std::span<const ObservationFrame> one[] = {history};
  PlanBatch(one, normals, actions);
}

void DiffusionPolicy::PlanBatch(std::span<const std::span<const ObservationFrame>> histories,
                                std::span<const float> normals, std::span<float> actions) {
  const size_t n = static_cast<size_t>(ActionsSize()), count = histories.size();
  const size_t per_decision = static_cast<size_t>(NormalsPerDecision());
  const size_t per_sample = static_cast<size_t>(NormalsPerSample());
  const size_t k = static_cast<size_t>(samples_), rows = count * k;
  if (count == 0 || actions.size() != count * n || normals.size() != count * per_decision)
    throw std::invalid_argument("DiffusionPolicy::Plan: need " + std::to_string(n) +
                                " actions and " + std::to_string(per_decision) +
                                " normal draws a decision, for at least one decision");
  const size_t dim = static_cast<size_t>(model_->unet.cond_dim);
  cond_.resize(rows * dim);
  eps_.resize(rows * n);
  for (size_t i = 0; i < count; ++i) {
    const std::span<float> first = std::span(cond_).subspan(i * k * dim, dim);
    EncodeHistory(histories[i], model_->observation, first);
    for (size_t s = 1; s < k; ++s)
      std::copy(first.begin(), first.end(), cond_.begin() + (i * k + s) * dim);
  }
  net_.SetConditions(cond_, static_cast<int>(rows));
  // Row r (decision r / k, its sample r % k) reads the r-th block of per_sample draws.
  // At temperature 1 they are used as they are (no copy, the same bits).
  auto draws = [&](size_t r, size_t step) -> std::span<const float> {
    const std::span<const float> z = normals.subspan(r * per_sample + step * n, n);
    if (temperature_ == 1.0f) return z;
    for (size_t j = 0; j < n; ++j) scaled_[j] = temperature_ * z[j];
    return scaled_;
  };
  // One sample a decision is denoised in place in `actions`; several in `drawn_`.
  drawn_.resize(k > 1 ? rows * n : 0);
  const std::span<float> x = k > 1 ? std::span<float>(drawn_) : actions;
  for (size_t r = 0; r < rows; ++r) {
    const std::span<const float> start = draws(r, 0);
    std::copy(start.begin(), start.end(), x.begin() + r * n);
  }
  for (size_t j = 0; j < plan_.size(); ++j) {
    net_.PredictNoise(plan_[j].t, x, eps_);
    for (size_t r = 0; r < rows; ++r)
      schedule_.Apply(plan_[j], std::span(eps_).subspan(r * n, n), x.subspan(r * n, n),
                      draws(r, j + 1));
  }
  if (k > 1)
    for (size_t i = 0; i < count; ++i)
      Combine(std::span<const float>(x).subspan(i * k * n, k * n), actions.subspan(i * n, n));
  for (size_t i = 0; i < count; ++i) {
    const std::span<float> a = actions.subspan(i * n, n);
    model_->normalizer.Unnormalize(a);
    ActionsToWorld(model_->observation, histories[i].back().state, histories[i].back().goal, a);
  }
}

void DiffusionPolicy::Combine(std::span<const float> plans, std::span<float> out) const {
  const size_t n = out.size(), k = plans.size() / n;
  auto plan = [&](size_t s) { return plans.subspan(s * n, n); };
  if (consensus_ == Consensus::kMean) {
    for (size_t j = 0; j < n; ++j) {
      double sum = 0.0;
      for (size_t s = 0; s < k; ++s) sum += plan(s)[j];
      out[j] = static_cast<float>(sum / static_cast<double>(k));
    }
    return;
  }
  size_t best = 0;
  double best_total = std::numeric_limits<double>::infinity();
  for (size_t s = 0; s < k; ++s) {
    double total = 0.0;
    for (size_t o = 0; o < k; ++o) {
      double d2 = 0.0;
      for (size_t j = 0; j < n; ++j) {
        const double d = static_cast<double>(plan(s)[j]) - plan(o)[j];
        d2 += d * d;
      }
      total += std::sqrt(d2);
    }
    if (total < best_total) best_total = total, best = s;
  }
  std::copy(plan(best).begin(), plan(best).end(), out.begin());
}

DiffusionPolicy::Consensus ConsensusFromName(std::string_view name) {
  if (name == "medoid") return DiffusionPolicy::Consensus::kMedoid;
  if (name == "mean") return DiffusionPolicy::Consensus::kMean;
  throw std::invalid_argument("consensus = '" + std::string(name) +
                              "'; must be 'medoid' or 'mean'");
}

const char* ConsensusName(DiffusionPolicy::Consensus consensus) {
  return consensus == DiffusionPolicy::Consensus::kMean ? "mean" : "medoid";
}

}  // namespace glimpse
