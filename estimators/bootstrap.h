// Nonparametric bootstrap over trajectories: percentile intervals and standard errors.
//
// Resampling the N trajectories with replacement gives trajectory i an integer weight
// w_i (its multiplicity; w ~ Multinomial(N; 1/N, ..., 1/N)), so replicate b maximises
//   l_b(theta) = sum_i w_i l_i(theta),
// l_i the engine's per-trajectory log-likelihood (natural log, higher is better). The
// interval of a parameter at `level` is the [(1 - level) / 2, (1 + level) / 2]
// percentile pair of its B replicate maxima (linear interpolation between order
// statistics, R's type 7); its standard error is their sample standard deviation.
//
// Search: every replicate starts at the full-data estimate x_hat and runs a pattern
// search on the lattice x_hat + m * h / 2^refinements (m integer, h the caller's
// initial step per parameter): polls along each axis, then along the diagonals, move
// on the first strict improvement, halve the step when none improves, stop below the
// lattice unit (diagonals at the finest step only). It uses no gradient (the cone's
// likelihood is piecewise constant in r_obs and theta_obs); where it stops on a flat
// piece, the replicate's maximum is the middle of that piece along each axis in turn
// (found by doubling and bisection), the convention of the exact profile's estimate.
// Replicates share lattice points, and the per-trajectory terms of each point are
// computed once (one engine evaluation) and cached, so a replicate costs weighted sums
// only. The engine is first restricted to x_hat +- box_steps * h (inside the bounds),
// which drops the candidates that box cannot detect; replicate maxima are confined to
// that box, and those that end on its edge are counted.
//
// Cost is one engine evaluation per distinct lattice point: with 500 trajectories and
// 200 replicates, about 150 for p_obs alone (seconds on one thread), about 1000 for
// the cone pair in its tiny restricted box (well under a second), about 10000 for all
// three (minutes on one thread: few points are shared in three dimensions).
//
// Randomness: draw k of replicate b (the index of the k-th resampled trajectory) is
// Uniform(kBootstrapStream, b, k) of RandomStream(seed, kEstimator), and replicates run
// in order over one cache, so the result is the same for any thread count.
//
//   BootstrapOptions options;  options.replicates = 200;
//   BootstrapResult b = BootstrapIntervals(engine, estimate, estimated, lower, upper,
//                                          /*initial_steps=*/{0.001}, options);
//   std::cout << b.intervals[0].first << " .. " << b.intervals[0].second;
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "inference/trajectory_likelihood.h"

namespace glimpse {

struct BootstrapOptions {
  int replicates = 200;  // B, >= 2
  uint64_t seed = 1;     // addresses the multinomial draws
  // Weighted-objective evaluations of one replicate's pattern search, >= 1 (cheap:
  // sums over cached terms; a failed poll of 3 parameters costs 26). Centring on a
  // flat piece adds at most 4 log2(box / lattice unit) per parameter.
  int max_evaluations = 500;
  int refinements = 6;      // step halvings: the lattice unit is h / 2^refinements
  double box_steps = 16.0;  // half-width of the search box, in initial steps, >= 1
  double level = 0.95;      // of the percentile intervals, in (0, 1)

  // Names the violated field: "replicates = 1; must be >= 2".
  bool IsValid(std::string* why) const;
};

struct BootstrapResult {
  std::vector<std::pair<double, double>> intervals;  // per estimated parameter
  std::vector<double> standard_errors;               // per estimated parameter
  // Of the replicates' maxima; NaN for a parameter that did not vary across them.
  std::vector<std::vector<double>> correlation;
  std::vector<std::vector<double>> maxima;           // [replicate][estimated parameter]
  int replicates = 0;
  uint64_t seed = 0;
  int engine_evaluations = 0;     // distinct lattice points evaluated by the engine
  int objective_evaluations = 0;  // weighted sums, all replicates
  int budget_exhausted = 0;       // replicates stopped by max_evaluations
  int at_box_edge = 0;            // replicates whose maximum lies on the box's edge
  // The same search on the full data (unit weights): its maximum (estimated
  // parameters) and how far it climbs above the estimate, in nats. A gain > 0 says
  // the estimate is not a local maximum, so the replicates, which start there,
  // measure the search as much as the data.
  std::vector<double> full_data_maximum;
  double full_data_gain = 0.0;
  double wall_seconds = 0.0;
  std::string method;

  std::string BriefReport() const;
};

// The multiplicities of replicate `replicate`: N draws of a trajectory index, summing
// to N.
std::vector<int> BootstrapWeights(uint64_t seed, int replicate, size_t trajectories);

// sum_i w_i l_i in index order, skipping zero weights (so a -inf term of an unsampled
// trajectory does not count); -inf if any counted term is non-finite.
double WeightedLogLikelihood(std::span<const double> per_trajectory,
                             std::span<const int> weights);

// `estimate` is a full parameter vector inside [lower, upper] and the engine's box;
// `estimated` indexes the parameters resampled; `initial_steps` (one per estimated
// parameter, > 0) sets the first poll's step, best about a standard error or the half
// width of the profile interval. Throws std::invalid_argument naming the field for
// bad options or arguments.
BootstrapResult BootstrapIntervals(const TrajectoryLikelihood& engine,
                                   const std::vector<double>& estimate,
                                   const std::vector<int>& estimated,
                                   const std::vector<double>& lower,
                                   const std::vector<double>& upper,
                                   const std::vector<double>& initial_steps,
                                   const BootstrapOptions& options);

}  // namespace glimpse
