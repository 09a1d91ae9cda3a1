#include "models/diffusion/diffusion_policy.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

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

// The ensemble's models must plan the same thing from the same encoding.
void CheckAgreesWithFirst(const DiffusionModel& first, const DiffusionModel& other,
                          size_t index) {
  auto refuse = [&](const std::string& field) {
    throw std::invalid_argument("diffusion policy: model " + std::to_string(index) +
                                " of the ensemble differs from model 0 in " + field);
  };
  if (!(other.observation == first.observation)) refuse("its observation encoding");
  if (!(other.policy == first.policy)) refuse("its policy settings");
  if (other.unet.horizon != first.unet.horizon) refuse("unet.horizon");
  if (other.unet.action_dim != first.unet.action_dim) refuse("unet.action_dim");
}

bool SameRanges(const ActionNormalizer& a, const ActionNormalizer& b) {
  return a.min() == b.min() && a.max() == b.max();
}

std::vector<DiffusionModel> One(DiffusionModel model) {
  std::vector<DiffusionModel> models;
  models.push_back(std::move(model));
  return models;
}

}  // namespace

DiffusionPolicy::DiffusionPolicy(DiffusionModel model, const std::string& sampler,
                                 int executed_actions, double temperature, int samples,
                                 Consensus consensus, WeightPrecision precision)
    : DiffusionPolicy(One(std::move(model)), sampler, executed_actions, temperature, samples,
                      consensus, precision) {}

DiffusionPolicy::DiffusionPolicy(std::vector<DiffusionModel> models, const std::string& sampler,
                                 int executed_actions, double temperature, int samples,
                                 Consensus consensus, WeightPrecision precision)
    : temperature_(static_cast<float>(temperature)), samples_(samples), consensus_(consensus) {
  if (models.empty()) throw std::invalid_argument("diffusion policy: no model");
  for (size_t i = 0; i < models.size(); ++i) {
    auto model = std::make_shared<const DiffusionModel>(
        Validated(std::move(models[i]), executed_actions));
    if (i > 0) CheckAgreesWithFirst(*members_.front().model, *model, i);
    UnetForward net(model->unet, model->weights, precision);
    members_.push_back(Member{std::move(model), std::move(net)});
  }
  const DiffusionModel& first = *members_.front().model;
  schedule_ = NoiseSchedule(first.policy.diffusion_steps);
  plan_ = PlanFromName(schedule_, sampler.empty() ? first.policy.sampler : sampler);
  scaled_.resize(ActionsSize());
  if (!(std::isfinite(temperature) && temperature >= 0.0))
    throw std::invalid_argument("diffusion policy: temperature = " + std::to_string(temperature) +
                                "; must be finite and >= 0");
  if (samples < 1)
    throw std::invalid_argument("diffusion policy: samples = " + std::to_string(samples) +
                                "; must be >= 1");
  if (static_cast<size_t>(samples) < members_.size())
    throw std::invalid_argument("diffusion policy: samples = " + std::to_string(samples) +
                                " for an ensemble of " + std::to_string(members_.size()) +
                                " models; each model draws at least one plan a decision");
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
  const size_t members = members_.size();
  if (count == 0 || actions.size() != count * n || normals.size() != count * per_decision)
    throw std::invalid_argument("DiffusionPolicy::Plan: need " + std::to_string(n) +
                                " actions and " + std::to_string(per_decision) +
                                " normal draws a decision, for at least one decision");
  const DiffusionModel& first = model();
  const size_t dim = static_cast<size_t>(first.unet.cond_dim);
  encoded_.resize(count * dim);
  for (size_t i = 0; i < count; ++i)
    EncodeHistory(histories[i], first.observation, std::span(encoded_).subspan(i * dim, dim));
  // Global row r (decision r / k, its sample r % k) reads the r-th block of per_sample
  // draws. At temperature 1 they are used as they are (no copy, the same bits).
  auto draws = [&](size_t r, size_t step) -> std::span<const float> {
    const std::span<const float> z = normals.subspan(r * per_sample + step * n, n);
    if (temperature_ == 1.0f) return z;
    for (size_t j = 0; j < n; ++j) scaled_[j] = temperature_ * z[j];
    return scaled_;
  };
  // One sample a decision is denoised in place in `actions`; several in `drawn_`.
  drawn_.resize(k > 1 ? rows * n : 0);
  const std::span<float> all = k > 1 ? std::span<float>(drawn_) : actions;
  for (size_t m = 0; m < members; ++m) {
    Member& member = members_[m];
    // Model m draws samples m, m + M, ... of every decision, as one batch.
    rows_.clear();
    for (size_t i = 0; i < count; ++i)
      for (size_t s = m; s < k; s += members) rows_.push_back(i * k + s);
    const size_t local = rows_.size();
    cond_.resize(local * dim);
    eps_.resize(local * n);
    for (size_t l = 0; l < local; ++l)
      std::copy_n(encoded_.begin() + (rows_[l] / k) * dim, dim, cond_.begin() + l * dim);
    member.net.SetConditions(cond_, static_cast<int>(local));
    // A lone model denoises its rows where they end up; an ensemble's gather there after.
    member_x_.resize(members > 1 ? local * n : 0);
    const std::span<float> x = members > 1 ? std::span<float>(member_x_) : all;
    for (size_t l = 0; l < local; ++l) {
      const std::span<const float> start = draws(rows_[l], 0);
      std::copy(start.begin(), start.end(), x.begin() + l * n);
    }
    for (size_t j = 0; j < plan_.size(); ++j) {
      member.net.PredictNoise(plan_[j].t, x, eps_);
      for (size_t l = 0; l < local; ++l)
        schedule_.Apply(plan_[j], std::span(eps_).subspan(l * n, n), x.subspan(l * n, n),
                        draws(rows_[l], j + 1));
    }
    if (members == 1) continue;
    for (size_t l = 0; l < local; ++l) {
      const std::span<float> plan = x.subspan(l * n, n);
      // Into the first model's normalised units, where the consensus is taken (models
      // trained on the same data share them: no rounding then).
      if (!SameRanges(member.model->normalizer, first.normalizer)) {
        member.model->normalizer.Unnormalize(plan);
        first.normalizer.Normalize(plan);
      }
      std::copy(plan.begin(), plan.end(), all.begin() + rows_[l] * n);
    }
  }
  if (k > 1)
    for (size_t i = 0; i < count; ++i)
      Combine(std::span<const float>(drawn_).subspan(i * k * n, k * n), actions.subspan(i * n, n));
  for (size_t i = 0; i < count; ++i) {
    const std::span<float> a = actions.subspan(i * n, n);
    first.normalizer.Unnormalize(a);
    ActionsToWorld(first.observation, histories[i].back().state, histories[i].back().goal, a);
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
