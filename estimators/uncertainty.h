// Uncertainty of an estimate: 95% intervals and the correlation of the parameters.
//
// Intervals are profile-likelihood intervals, {x : P(x) >= log L_max - c}, with a cut c
// that depends on how the likelihood depends on the parameter:
//   - smooth in it (p_obs): Wilks's c = chi-square(1) quantile of `level` / 2, 1.92
//     nats at 95%;
//   - a threshold (the cone's r_obs, theta_obs): the likelihood is a staircase along
//     it, changing only where an obstacle crosses the cone's edge, and Wilks's theorem
//     does not hold. The log-likelihood ratio of the true value is, as for a change
//     point (Hinkley 1970), the larger of the maxima of two random walks with negative
//     drift, one on either side of the estimate, in the limit of many small steps
//     max(E1, E2) with E1, E2 independent Exp(1); c = -log(1 - sqrt(level)), 3.68 nats
//     at 95% (ThresholdProfileCut). On 60 noisy datasets of 200 trajectories the
//     intervals of r_obs and theta_obs covered the truth 50 and 49 times with 1.92,
//     60 and 59 times with 3.68 (README, "How far to trust the intervals").
// By default P is the full profile (estimators/full_profile.h): along each estimated
// parameter the others are re-optimised by exact coordinate sweeps, so the interval
// follows the ridges where parameters trade off (r_obs against theta_obs at the cone's
// corner, the cone's area against p_obs). It starts from, and contains, the
// conditional interval (the others at the estimate), which is what `full_profile =
// false` returns, much faster:
//   - threshold parameters: exactly, from the exact profile
//     (inference/profile_likelihood.h), as the hull of the pieces above the cut,
//     widened for pairs of them along their ridge;
//   - the others (p_obs): by bracketing and bisection on the likelihood.
// If the full profiles meet a point above the estimate, the estimate was not the
// maximum: the intervals are computed again around that point (`improved_estimate`).
//
// Standard errors and correlation: for the smooth parameters, from the Hessian H of the
// likelihood at the estimate, C = (-H)^-1, by central differences at steps of about one
// standard error (estimators/local_curvature.h), plain and in the sandwich form from the
// per-trajectory scores. Threshold parameters have none (NaN): no curvature describes a
// staircase, and their estimates converge at rate n rather than sqrt(n), so they are
// held at the estimate without changing the others' asymptotic covariance. The
// bootstrap (estimators/bootstrap.h) gives standard errors and correlations of all, but
// is no cure for thresholds: as for change points, resampling trajectories does not
// reproduce their estimate's spread (its intervals covered less often than Wilks's).
#pragma once

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "inference/trajectory_likelihood.h"

namespace glimpse {

struct UncertaintyOptions {
  double level = 0.95;
  // Re-optimise the other parameters along each profile (see above); false holds them
  // at the estimate (conditional intervals, too narrow where parameters trade off).
  bool full_profile = true;
  // Cut threshold parameters at Wilks's 1.92 nats too, as the published code did: for
  // comparison only (benchmarks/interval_coverage.cc); their intervals then cover the
  // truth less often than `level` says.
  bool wilks_for_thresholds = false;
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
  // Standard errors of the smooth parameters: from (-H)^-1, and the sandwich
  // H^-1 (sum_tau s s^T) H^-1 with s the per-trajectory scores (robust to a
  // misspecified noise model). NaN for threshold parameters, for a parameter estimated
  // on a bound of its box (p_obs = 1), and where the likelihood is not concave:
  // `method` names them.
  std::vector<double> standard_errors, sandwich_standard_errors;
  std::string method;
  // Non-empty when the profiles found a higher point than the estimate given (all
  // parameters); the correlation is centred there, and so are the intervals unless
  // max_restarts ran out (`method` then says so). `improvement` is its gain in
  // log-likelihood.
  std::vector<double> improved_estimate;
  double improvement = 0.0;
  int profile_evaluations = 0;    // likelihood evaluations spent on full profiles
  int curvature_evaluations = 0;  // and on the Hessian
};

// Half the chi-square(1) quantile of `level`: the profile-likelihood cut in nats for a
// parameter the likelihood is smooth in (Wilks).
double ProfileCut(double level);

// The cut for a threshold parameter (r_obs, theta_obs of the cone): the `level`
// quantile of max(E1, E2), E1, E2 independent Exp(1), -log(1 - sqrt(level)); 3.68 nats
// at 95%, against Wilks's 1.92.
double ThresholdProfileCut(double level);

Uncertainty EstimateUncertainty(const TrajectoryLikelihood& engine,
                                const std::vector<double>& estimate,
                                const std::vector<int>& estimated,
                                const std::vector<double>& lower,
                                const std::vector<double>& upper,
                                const UncertaintyOptions& options);

}  // namespace glimpse
