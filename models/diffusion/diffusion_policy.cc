#include "models/diffusion/diffusion_policy.h"

#include <algorithm>
#include <cmath>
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
                                 int executed_actions, double temperature)
    : model_(std::make_shared<const DiffusionModel>(
          Validated(std::move(model), executed_actions))),
      schedule_(model_->policy.diffusion_steps),
      plan_(PlanFromName(schedule_, sampler.empty() ? model_->policy.sampler : sampler)),
      temperature_(static_cast<float>(temperature)),
      net_(model_->unet, model_->weights),
      cond_(model_->unet.cond_dim),
      eps_(ActionsSize()),
      scaled_(ActionsSize()) {
  if (!(std::isfinite(temperature) && temperature >= 0.0))
    throw std::invalid_argument("diffusion policy: temperature = " + std::to_string(temperature) +
                                "; must be finite and >= 0");
}

void DiffusionPolicy::Plan(std::span<const ObservationFrame> history,
                           std::span<const float> normals, std::span<float> actions) {
  const size_t n = static_cast<size_t>(ActionsSize());
  if (actions.size() != n || normals.size() != static_cast<size_t>(NormalsPerDecision()))
    throw std::invalid_argument("DiffusionPolicy::Plan: need " + std::to_string(n) +
                                " actions and " + std::to_string(NormalsPerDecision()) +
                                " normal draws");
  EncodeHistory(history, model_->observation, cond_);
  net_.SetCondition(cond_);
  // At temperature 1 the draws are used as they are (no copy, the same bits).
  auto draws = [&](size_t k) -> std::span<const float> {
    const std::span<const float> z = normals.subspan(k * n, n);
    if (temperature_ == 1.0f) return z;
    for (size_t i = 0; i < n; ++i) scaled_[i] = temperature_ * z[i];
    return scaled_;
  };
  const std::span<const float> start = draws(0);
  std::copy(start.begin(), start.end(), actions.begin());
  for (size_t j = 0; j < plan_.size(); ++j) {
    net_.PredictNoise(plan_[j].t, actions, eps_);
    schedule_.Apply(plan_[j], eps_, actions, draws(j + 1));
  }
  model_->normalizer.Unnormalize(actions);
  ActionsToWorld(model_->observation, history.back().state, actions);
}

}  // namespace glimpse
