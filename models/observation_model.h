// The observation factor the engine consumes: an observation space composed with the
// detection factor. Its parameter vector is the space's parameters followed by p_obs,
// and its output for one obstacle is q = p_obs * membership (detection.h).
//
//   ObservationModel model(std::make_unique<ConeObservationSpace>());
//   // model.parameters(): r_obs, theta_obs, p_obs
//   auto bound = model.Bind(std::vector<double>{55.0, 0.392, 0.75});
//   double q = bound->Probability(obstacle);
#pragma once

#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "models/observation_space.h"

namespace glimpse {

class DetectionFunction {
 public:
  DetectionFunction(std::unique_ptr<Membership> membership, double p_obs)
      : membership_(std::move(membership)), p_obs_(p_obs) {}

  double Probability(const SensedObstacle& o) const { return p_obs_ * membership_->Weight(o); }
  void Probabilities(std::span<const SensedObstacle> obstacles, std::span<double> q) const {
    membership_->Weights(obstacles, q);
    for (double& v : q) v *= p_obs_;
  }
  double p_obs() const { return p_obs_; }

 private:
  std::unique_ptr<Membership> membership_;
  double p_obs_;
};

class ObservationModel {
 public:
  explicit ObservationModel(std::shared_ptr<const ObservationSpace> space);

  // The space's parameters, then p_obs.
  const std::vector<ParameterSpec>& parameters() const { return parameters_; }
  const ObservationSpace& space() const { return *space_; }
  std::shared_ptr<const ObservationSpace> shared_space() const { return space_; }

  // Conservative candidate test over the box [lower, upper] of all parameters.
  bool MayDetect(const SensedObstacle& o, std::span<const double> lower,
                 std::span<const double> upper) const;

  // The space's Reach over the box up to `upper` (ObservationSpace::Reach).
  double Reach(std::span<const double> upper) const {
    return space_->Reach(upper.first(parameters_.size() - 1));
  }

  // True if the detection probability of `o` is the same, p_obs, for every parameter
  // vector in [lower, upper]: p_obs fixed and the obstacle surely inside.
  bool ConstantProbability(const SensedObstacle& o, std::span<const double> lower,
                           std::span<const double> upper) const {
    const size_t n = parameters_.size() - 1;
    return lower[n] == upper[n] && space_->AlwaysInside(o, lower.first(n), upper.first(n));
  }

  // The space's MembershipThreshold for a space parameter; none for p_obs.
  std::optional<double> MembershipThreshold(const SensedObstacle& o, int index,
                                            std::span<const double> params) const {
    if (index < 0 || index + 1 >= static_cast<int>(parameters_.size())) return std::nullopt;
    return space_->MembershipThreshold(o, index, params.first(parameters_.size() - 1));
  }

  // Smooth detection probability q = p_obs * smooth membership and its gradient with
  // respect to all parameters (p_obs last); false if the space has no smooth form.
  bool SmoothProbability(const SensedObstacle& o, std::span<const double> params,
                         double temperature, double* q, std::span<double> gradient) const {
    const size_t n = parameters_.size() - 1;
    double w = 0.0;
    if (!space_->SmoothWeight(o, params.first(n), temperature, &w, gradient.first(n)))
      return false;
    const double p_obs = params[n];
    for (size_t i = 0; i < n; ++i) gradient[i] *= p_obs;
    gradient[n] = w;
    *q = p_obs * w;
    return true;
  }

  // Throws std::invalid_argument naming the parameter when a value is out of range.
  std::unique_ptr<DetectionFunction> Bind(std::span<const double> params) const;

 private:
  std::shared_ptr<const ObservationSpace> space_;
  std::vector<ParameterSpec> parameters_;
};

}  // namespace glimpse
