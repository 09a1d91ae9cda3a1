// The full profile of one parameter: the other estimated parameters re-optimised.
//
// The profile of parameter i is P_i(v) = max over the other estimated parameters of
// log L(v, others), and its level-q interval is {v : P_i(v) >= log L_max - q / 2}.
// Holding the others at the estimate instead (the conditional profile) gives intervals
// that are too narrow wherever parameters trade off: a slightly larger cone with a
// slightly smaller p_obs, or r_obs against theta_obs at the cone's corner. It is also
// blind to an estimate that stopped short of the maximum, whereas P_i(truth_i) is at
// least log L(truth), so a full interval covers the truth whenever the truth's own
// likelihood is above the cut.
//
// P_i(v) comes from the exact coordinate sweeps of ProfileEstimator with parameter i
// fixed at v, started from the maximiser found for the nearest v evaluated before:
// the sweeps follow the ridge outwards step by step instead of restarting from the
// estimate. Every point the sweeps reach is a feasible parameter vector, so the
// highest one met is kept: when it beats the estimate, the estimate was not the
// maximum (EstimateUncertainty then starts again from it).
//
//   FullProfile profile(engine, estimate, {0, 1, 2}, lower, upper, /*index=*/0);
//   auto [lo, hi] = FullProfileInterval(profile, conditional, best - 1.92);
#pragma once

#include <map>
#include <utility>
#include <vector>

#include "inference/profile_likelihood.h"
#include "inference/trajectory_likelihood.h"

namespace glimpse {

class FullProfile {
 public:
  // `lower`, `upper`: full vectors inside the engine's box; `estimate` the starting
  // maximiser, `estimated` the indices searched, `index` one of them. `scales` (a full
  // vector, or empty for the box widths) sizes the searches of the other parameters
  // around their last maximiser: a smooth one +/- 2 scales to 1e-3 of a scale,
  // widened while its maximum sits near the bracket's edge; a threshold one +/- 8
  // scales, widened while its best piece is cut (ExactProfileAround). The conditional
  // intervals' widths are the natural scales.
  FullProfile(const TrajectoryLikelihood& engine, std::vector<double> estimate,
              std::vector<int> estimated, std::vector<double> lower,
              std::vector<double> upper, int index, std::vector<double> scales = {});

  // max over the other estimated parameters of log L with parameter `index` at v
  // (clamped to its bounds): the best point the sweeps find, a lower bound on the
  // true maximum that is exact along every axis.
  double operator()(double v);

  // The maximiser found for the v evaluated nearest to `v` (the estimate before any).
  const std::vector<double>& NearestMaximiser(double v) const;

  // For a threshold parameter: the exact conditional profile along it through the
  // maximiser nearest to v. Each of its pieces bounds P from below there.
  ProfileCurve ConditionalThrough(double v);

  int index() const { return index_; }
  double center() const { return center_; }  // the estimate's value of the parameter
  bool is_threshold() const { return threshold_; }
  double lower() const { return lower_[index_]; }
  double upper() const { return upper_[index_]; }
  // Likelihood evaluations spent (an exact sweep counts as one).
  int evaluations() const { return evaluations_; }
  // The highest point met so far, all parameters, and its log-likelihood.
  const std::vector<double>& best_point() const { return best_point_; }
  double best_value() const { return best_value_; }

 private:
  const TrajectoryLikelihood& engine_;
  std::vector<int> estimated_;
  std::vector<double> lower_, upper_, scales_;
  int index_;
  double center_;
  bool threshold_;
  std::map<double, std::vector<double>> maximisers_;  // v -> argmax, v at the estimate first
  std::vector<double> best_point_;
  double best_value_;
  int evaluations_ = 0;
};

// The interval {v : profile(v) >= cut} around the estimate, grown from `conditional`
// (which the full interval contains). A threshold parameter first looks just across
// each conditional end (a piece boundary, where its step function drops) and stops
// there if the profile is below the cut; otherwise, as for a smooth parameter, steps
// double outwards until the profile falls below the cut. The crossing is then found
// to `relative_tolerance` of the conditional width: by bisection for a threshold,
// whose exact conditional profile through the last point inside then closes the end
// on a piece boundary, and by TOMS 748 (level_crossing.h) for a smooth parameter.
std::pair<double, double> FullProfileInterval(FullProfile& profile,
                                              std::pair<double, double> conditional,
                                              double cut, double relative_tolerance = 0.01);

}  // namespace glimpse
