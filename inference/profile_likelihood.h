// The exact profile of the hard-threshold likelihood along one parameter.
//
// With a 0/1 observation space (the cone), the log-likelihood as a function of r_obs
// (or theta_obs) with every other parameter fixed is a step function: it changes only
// at the values where some candidate of some step enters the space. Each candidate's
// entry value comes from ObservationSpace::MembershipThreshold; sorting them once and
// sweeping upwards, updating only the step whose candidate entered, gives the whole
// curve exactly, at the cost of about one likelihood evaluation plus a sort.
//
//   ProfileCurve c = ExactProfile(engine, params, /*index=*/0, 40.0, 70.0);
//   auto [lo, hi] = c.Interval(3.68);  // 95% for a threshold (ThresholdProfileCut,
//                                      // estimators/uncertainty.h); Wilks's 1.92 is
//                                      // not, along a staircase
#pragma once

#include <span>
#include <string>
#include <utility>
#include <vector>

#include "inference/trajectory_likelihood.h"

namespace glimpse {

struct ProfileCurve {
  std::string parameter;
  // The log-likelihood equals values[k] on [breakpoints[k], breakpoints[k + 1]) (the
  // last piece closes at `upper`). breakpoints[0] = lower.
  std::vector<double> breakpoints;
  std::vector<double> values;
  double lower = 0.0, upper = 0.0;

  size_t ArgMax() const;                      // the first piece with the largest value
  std::pair<double, double> Piece(size_t k) const;
  double Best() const;                        // midpoint of the best piece
  // Hull of the pieces within `drop` of the maximum.
  std::pair<double, double> Interval(double drop) const;
};

// Whether the engine's observation space gives membership thresholds for parameter
// `index` (so ExactProfile applies); false too when the dataset has no candidates.
bool HasThreshold(const TrajectoryLikelihood& engine, int index,
                  std::span<const double> params);

// Each piece's value is what engine.Evaluate gives inside it: a live step (no table)
// with more than max_exact_candidates active candidates is, as there, a Monte Carlo
// estimate from the engine's draws (common random numbers: constant between crossings).
// Throws std::invalid_argument if the model has no threshold for parameter `index`,
// if the engine forces Monte Carlo, or if [lower, upper] leaves the engine's box.
ProfileCurve ExactProfile(const TrajectoryLikelihood& engine, std::span<const double> params,
                          int index, double lower, double upper);

// ExactProfile over [x - half_width, x + half_width] within [lower, upper], x the
// current value params[index], the half-width doubled while the best piece is cut by
// the range (it then may go on beyond it). A sweep costs one update per crossing in
// its range, so a local search sweeps a window; the best piece it returns is the best
// along the axis near x, not necessarily in the whole of [lower, upper]. Counts the
// sweeps into *sweeps when given.
ProfileCurve ExactProfileAround(const TrajectoryLikelihood& engine,
                                std::span<const double> params, int index, double lower,
                                double upper, double half_width, int* sweeps = nullptr);

}  // namespace glimpse
