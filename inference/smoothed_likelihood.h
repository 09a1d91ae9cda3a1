// The smoothed log-likelihood: the engine's exact marginal with the hard membership
// replaced by the observation space's smooth stand-in (ObservationSpace::SmoothWeight)
// at a temperature, which makes it a smooth, deterministic function of every
// parameter, with an exact gradient:
//
//   d log L_t / d theta = sum_i (d log L_t / d q_i) (d q_i / d theta),
//   d log L_t / d q_i   = sum_z (d O(z) / d q_i) pi(u_t | z) / L_t,
//
// d q_i / d theta from Ceres Jets through the templated smooth kernel. Per-trajectory
// gradients (scores) are returned too, for the sandwich covariance. Candidates whose
// smooth weight is below kNegligibleWeight count as outside. A step's subsets are
// summed linearly when every q < 1 and the sum is far above exp's range, and in logs
// otherwise, so a step is finite whenever one subset with a non-zero weight has a
// finite log pi; a subset with a zero weight (leaving out a candidate with q = 1, at
// p_obs = 1) counts for nothing, in the value and in the gradient.
//
//   SmoothedLikelihood smooth(engine);
//   SmoothedValue v = smooth.Evaluate(params, 0.01);  // v.value, v.gradient
#pragma once

#include <span>
#include <vector>

#include "inference/trajectory_likelihood.h"

namespace glimpse {

struct SmoothedValue {
  double value = 0.0;
  std::vector<double> gradient;                     // one entry per model parameter
  std::vector<std::vector<double>> per_trajectory;  // scores, when asked for
};

class SmoothedLikelihood {
 public:
  static constexpr double kNegligibleWeight = 1e-12;

  // Throws std::invalid_argument if the observation space has no smooth form or the
  // engine holds live (untabled) steps.
  explicit SmoothedLikelihood(const TrajectoryLikelihood& engine);

  // Throws std::invalid_argument where the engine's Evaluate would (params outside its
  // box or the model's range) and on a temperature that is not finite and > 0.
  SmoothedValue Evaluate(std::span<const double> params, double temperature,
                         bool per_trajectory = false) const;

 private:
  const TrajectoryLikelihood& engine_;
};

}  // namespace glimpse
