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
  const std::span<const ObservationFrame> one[] = {history};
  PlanBatch(one, normals, actions);
}

void DiffusionPolicy::PlanBatch(std::span<const std::span<const ObservationFrame>> histories,
                                std::span<const float> normals, std::span<float> actions) {
  const size_t n = static_cast<size_t>(ActionsSize()), count = histories.size();
  const size_t per_decision = static_cast<size_t>(NormalsPerDecision());
  if (count == 0 || actions.size() != count * n || normals.size() != count * per_decision)
    throw std::invalid_argument("DiffusionPolicy::Plan: need " + std::to_string(n) +
                                " actions and " + std::to_string(per_decision) +
                                " normal draws a decision, for at least one decision");
  const size_t dim = static_cast<size_t>(model_->unet.cond_dim);
  cond_.resize(count * dim);
  eps_.resize(count * n);
  for (size_t i = 0; i < count; ++i)
    EncodeHistory(histories[i], model_->observation, std::span(cond_).subspan(i * dim, dim));
  net_.SetConditions(cond_, static_cast<int>(count));
  // Decision i's k-th draws. At temperature 1 they are used as they are (no copy, the
  // same bits).
  auto draws = [&](size_t i, size_t k) -> std::span<const float> {
    const std::span<const float> z = normals.subspan(i * per_decision + k * n, n);
    if (temperature_ == 1.0f) return z;
    for (size_t j = 0; j < n; ++j) scaled_[j] = temperature_ * z[j];
    return scaled_;
  };
  for (size_t i = 0; i < count; ++i) {
    const std::span<const float> start = draws(i, 0);
    std::copy(start.begin(), start.end(), actions.begin() + i * n);
  }
  for (size_t j = 0; j < plan_.size(); ++j) {
    net_.PredictNoise(plan_[j].t, actions, eps_);
    for (size_t i = 0; i < count; ++i)
      schedule_.Apply(plan_[j], std::span(eps_).subspan(i * n, n), actions.subspan(i * n, n),
                      draws(i, j + 1));
  }
  for (size_t i = 0; i < count; ++i) {
    const std::span<float> a = actions.subspan(i * n, n);
    model_->normalizer.Unnormalize(a);
    ActionsToWorld(model_->observation, histories[i].back().state, a);
  }
}

}  // namespace glimpse
