// Uncertainty of an estimate: 95% intervals and the correlation of the parameters.
//
// Intervals are profile-likelihood intervals, {x : P(x) >= log L_max - q / 2} with q
// the chi-square(1) quantile of `level` (1.92 nats at 95%). By default P is the full
// profile (estimators/full_profile.h): along each estimated parameter the others are
// re-optimised by exact coordinate sweeps, so the interval follows the ridges where
// parameters trade off (r_obs against theta_obs at the cone's corner, the cone's area
// against p_obs) and covers at the nominal rate. It starts from, and contains, the
// conditional interval (the others at the estimate), which is what `full_profile =
// false` returns, much faster:
//   - parameters with membership thresholds (r_obs, theta_obs of the cone): exactly,
//     from the exact profile (inference/profile_likelihood.h), as the hull of the
//     pieces above the cut, widened for pairs of them along their ridge;
//   - the others (p_obs): by bracketing and bisection on the hard likelihood.
// If the full profiles meet a point above the estimate, the estimate was not the
// maximum: the intervals are computed again around that point (`improved_estimate`).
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
  // Re-optimise the other parameters along each profile (see above); false holds them
  // at the estimate (conditional intervals, too narrow where parameters trade off).
  bool full_profile = true;
  // A point the profiles meet counts as better than the estimate when it is higher by
  // more than this many nats; the intervals then restart from it, at most
  // max_restarts times. One met after the last restart is still reported as
  // improved_estimate, with the intervals of the pass that met it.
  double improvement_tolerance = 1e-6;
  int max_restarts = 3;

  bool IsValid(std::string* why) const;
};

struct Uncertainty {
  std::vector<std::pair<double, double>> intervals;  // per estimated parameter
  std::vector<std::vector<double>> correlation;      // NaN where unavailable
  // Standard errors of the smoothed likelihood's maximiser: from (-H)^-1, and the
  // sandwich H^-1 (sum_tau s s^T) H^-1 with s the per-trajectory scores (robust to a
  // misspecified noise model). NaN where unavailable, and for a parameter estimated
  // on a bound of its box (p_obs = 1): H is taken over the others (`method` names it).
  std::vector<double> standard_errors, sandwich_standard_errors;
  std::string method;
  // Non-empty when the profiles found a higher point than the estimate given (all
  // parameters); the correlation is centred there, and so are the intervals unless
  // max_restarts ran out (`method` then says so). `improvement` is its gain in
  // log-likelihood.
  std::vector<double> improved_estimate;
  double improvement = 0.0;
  int profile_evaluations = 0;  // likelihood evaluations spent on full profiles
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
