// Observation space: which obstacles an agent could notice from where it stands.
//
// An ObservationSpace maps an obstacle, expressed in the sensor frame (x along the
// sensor orientation psi), to a membership weight in [0, 1]: 1 inside, 0 outside, and
// anything in between for graded models (a cone that fades with distance). The
// detection factor multiplies it by p_obs, so the probability that obstacle i is
// noticed at a step is q_i = p_obs * membership_i, independently across obstacles and
// steps.
//
// How to add your own (see examples/custom_observation_model.cc):
//   1. derive from ObservationSpace and list your parameters in parameters();
//   2. implement MayIntersect: a conservative "could membership be > 0 for some
//      parameter in [lower, upper]?", which lets the engine precompute, once per
//      dataset, the only obstacles whose detection can depend on the parameters;
//   3. implement Bind: fix the parameters and return a Membership whose Weight() is the
//      hot call (precompute anything that depends on the parameters alone there).
//   Then check it with glimpse::CheckObservationSpace (observation_space_check.h).
#pragma once

#include <cmath>
#include <limits>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "models/parameter.h"

namespace glimpse {

// An obstacle as the sensor sees it. Single precision on purpose: the engine streams
// millions of these per evaluation and is bound by memory traffic; 1e-7 relative is far
// below any precision an estimate can have, and the simulator and the engine build
// them identically, so both see the same membership.
struct SensedObstacle {
  float x = 0.0f;         // centre, along the sensor axis
  float y = 0.0f;         // centre, to the sensor's left
  float distance = 0.0f;  // |(x, y)|
  float radius = 0.0f;
};

inline SensedObstacle MakeSensedObstacle(double x, double y, double radius) {
  return {static_cast<float>(x), static_cast<float>(y),
          static_cast<float>(std::sqrt(x * x + y * y)), static_cast<float>(radius)};
}

// Membership for one fixed parameter vector.
class Membership {
 public:
  virtual ~Membership() = default;
  // Essential: weight in [0, 1].
  virtual double Weight(const SensedObstacle& obstacle) const = 0;
  // Optional: many at once; the default calls Weight for each.
  virtual void Weights(std::span<const SensedObstacle> obstacles,
                       std::span<double> weights) const {
    for (size_t i = 0; i < obstacles.size(); ++i) weights[i] = Weight(obstacles[i]);
  }
};

class ObservationSpace {
 public:
  virtual ~ObservationSpace() = default;
  // Essential: the parameters Bind reads, in order, with default bounds.
  virtual std::vector<ParameterSpec> parameters() const = 0;
  // Essential: conservative; false only if the weight is 0 for every parameter vector
  // in the box [lower, upper] (one entry per parameter).
  virtual bool MayIntersect(const SensedObstacle& obstacle, std::span<const double> lower,
                            std::span<const double> upper) const = 0;
  // Essential: fix the parameters. Throws std::invalid_argument on values it rejects.
  virtual std::unique_ptr<Membership> Bind(std::span<const double> params) const = 0;

  // Optional: for a 0/1 membership that is non-decreasing in parameter `index` with
  // the others at `params`, the value from which the obstacle is a member (-inf:
  // always, +inf: never). The exact profile (inference/profile_likelihood.h) needs it;
  // the default says the space has no such threshold.
  virtual std::optional<double> MembershipThreshold(const SensedObstacle& /*obstacle*/,
                                                    int /*index*/,
                                                    std::span<const double> /*params*/) const {
    return std::nullopt;
  }

  // Optional: true only if the weight is 1 for every parameter vector in [lower,
  // upper]. Lets a restricted engine treat a step whose candidates are all surely
  // inside as constant. The default (false) is always safe.
  virtual bool AlwaysInside(const SensedObstacle& /*obstacle*/, std::span<const double> /*lower*/,
                            std::span<const double> /*upper*/) const {
    return false;
  }

  // Optional: a distance R such that an obstacle whose disc is entirely farther than R
  // from the sensor (distance - radius > R) has weight 0 for every parameter vector in
  // the box up to `upper`. Lets the engine skip far obstacles before expressing them in
  // the sensor frame, which is most of them. The default (+inf) is always safe.
  virtual double Reach(std::span<const double> /*upper*/) const {
    return std::numeric_limits<double>::infinity();
  }

  // Optional: a smooth stand-in for the membership at temperature `temperature` (in
  // units of each parameter's scale; -> the hard membership as it goes to 0), with its
  // gradient with respect to the parameters. The Ceres refinement needs it; the
  // default says the space has none.
  virtual bool SmoothWeight(const SensedObstacle& /*obstacle*/, std::span<const double> /*params*/,
                            double /*temperature*/, double* /*weight*/,
                            std::span<double> /*gradient*/) const {
    return false;
  }

  virtual std::string name() const = 0;
};

}  // namespace glimpse
