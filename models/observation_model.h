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

  // Throws std::invalid_argument naming the parameter when a value is out of range.
  std::unique_ptr<DetectionFunction> Bind(std::span<const double> params) const;

 private:
  std::shared_ptr<const ObservationSpace> space_;
  std::vector<ParameterSpec> parameters_;
};

}  // namespace glimpse
