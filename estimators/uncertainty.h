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
// unit diagonal. The same Hessian gives standard errors, and with the per-trajectory
// scores the sandwich form.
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

  bool IsValid(std::string* why) const;
};

struct Uncertainty {
  std::vector<std::pair<double, double>> intervals;  // per estimated parameter
  std::vector<std::vector<double>> correlation;      // NaN where unavailable
  // Standard errors of the smoothed likelihood's maximiser: from (-H)^-1, and the
  // sandwich H^-1 (sum_tau s s^T) H^-1 with s the per-trajectory scores (robust to a
  // misspecified noise model). NaN where unavailable.
  std::vector<double> standard_errors, sandwich_standard_errors;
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
