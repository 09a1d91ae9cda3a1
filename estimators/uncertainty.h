// Uncertainty of an estimate: 95% intervals and the correlation of the parameters.
//
// Intervals are profile-likelihood intervals, {x : log L(x) >= log L(x_hat) - q / 2}
// with q the chi-square(1) quantile of `level` (1.92 nats at 95%), taken along each
// estimated parameter with the others held at the estimate:
//   - parameters with membership thresholds (r_obs, theta_obs of the cone): exactly,
//     from the exact profile (inference/profile_likelihood.h), as the hull of the
//     pieces above the cut;
//   - the others (p_obs): by bracketing and bisection on the hard likelihood.
// On the cone r_obs and theta_obs are pinned by hard crossings (the likelihood falls
// by thousands of nats within 1e-4 of them), so holding them fixed changes p_obs's
// interval by far less than its width: the conditional and the full profile agree.
//
// Correlation: from the Hessian of the smoothed log-likelihood at the estimate
// (finite differences of its exact gradient at `temperature`), C = (-H)^-1 scaled to
// unit diagonal; or, with bootstrap_replicates > 0, from the spread of profile
// re-estimates over trajectories resampled with replacement (seeded).
#pragma once

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "inference/trajectory_likelihood.h"

namespace glimpse {

struct UncertaintyOptions {
  double level = 0.95;
  double temperature = 0.0005;  // of the smoothed likelihood for the Hessian
  int bootstrap_replicates = 0;  // > 0: correlation (and intervals) by bootstrap
  uint64_t seed = 1;

  bool IsValid(std::string* why) const;
};

struct Uncertainty {
  std::vector<std::pair<double, double>> intervals;  // per estimated parameter
  std::vector<std::vector<double>> correlation;      // NaN where unavailable
  std::string method;
};

// Half the chi-square(1) quantile of `level`: the profile-likelihood cut in nats.
double ProfileCut(double level);

Uncertainty EstimateUncertainty(const TrajectoryLikelihood& engine,
                                const std::vector<double>& estimate,
                                const std::vector<int>& estimated,
                                const std::vector<double>& lower,
                                const std::vector<double>& upper,
                                const UncertaintyOptions& options);

}  // namespace glimpse
