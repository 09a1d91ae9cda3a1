// Bayesian optimisation with a Gaussian process (Jones, Schonlau and Welch 1998;
// Srinivas et al. 2010) for maximisation in a box, by default inside a trust region
// (TuRBO-1: Eriksson et al. 2019, "Scalable global optimization via local Bayesian
// optimization").
//
// The search runs in the unit box u in [0, 1]^d, x = lower + u (upper - lower) for the
// estimated parameters (the others keep problem.start). It evaluates the start and a
// Latin-hypercube design (initial_points in all), then repeats:
//   0. with a trust region: place the box, edge trust_region_length x shape_k in
//      coordinate k (clipped to the unit box), about the centre: the best observation
//      (the first of equals), or with Monte Carlo noise the evaluated point of best
//      posterior mean in the last fit; shape_k is 1, or with trust_region_anisotropic
//      the GP's length scales normalised to geometric mean 1 (at most 1e6 apart);
//   1. fit a GaussianProcess (Matern 5/2, ARD, hyperparameters by marginal likelihood,
//      warm-started from the previous iteration) to every evaluation so far, or with a
//      trust region to those near the box (NearbyPoints), their inputs rescaled so
//      that the box is the unit box; the Monte Carlo standard errors are known noise
//      (variance se^2), each non-finite value is replaced by (worst finite value -
//      non_finite_margin x finite range), and with warp_outputs y -> -log(1 + best - y);
//   2. recommend the maximiser of the posterior mean over the evaluated points, a fresh
//      Latin-hypercube candidate set (in the box) and the previous recommendation,
//      refined by a compass search on the mean (not the luckiest observation: with a
//      noisy objective that is a lucky draw of noise);
//   3. choose the next point in the box by the acquisition over the candidates, the
//      best few refined by a compass search: log expected improvement over the
//      incumbent (the best posterior mean at an evaluated point), or the upper
//      confidence bound mean + kappa sd;
//   4. with a trust region, after evaluating it: a success when it beats the best
//      observation (with noise: the centre's posterior mean) by more than
//      trust_region_improvement x max(1, |best|); the edge doubles after
//      trust_region_success_tolerance successes in a row (up to
//      trust_region_max_length) and halves after trust_region_failure_tolerance
//      failures in a row (TrustRegion).
// It stops when the budget or max_iterations is spent, or:
//   - with a trust region, when its edge falls below trust_region_min_length
//     (kConverged, "the trust region collapsed");
//   - without one, when the largest EI is below ei_tolerance x the output standard
//     deviation (kConverged), or the recommendation has moved less than
//     stall_tolerance (a fraction of the box, in the max norm) for stall_iterations
//     iterations (kNoImprovement).
// The result, with a trust region and an exact objective (every standard error 0), is
// the best observation and its value, as CEM's is: the GP's mean smooths the cliff the
// maximiser of a step-shaped likelihood sits next to. Otherwise it is the last
// recommendation, and its log_likelihood the objective evaluated there (one more
// evaluation, counted and kept in the budget). summary.trace holds, after each
// iteration, the best value observed and the result so far.
//
// Why a trust region: the cone likelihood is a step function of (r_obs, theta_obs)
// with a cliff of up to millions of nats on the small-cone side of its maximiser and
// a gentle staircase on the other. A GP over the whole box cannot resolve that corner
// (it stalls percent away); a box that halves on failures closes on it at any scale,
// since the GP is refitted in the box's own units each time.
// With a trust region the box, enlarged kFocusExpansion times, is announced to
// problem.focus (again when the box leaves it or has halved in every coordinate), so
// the objective may restrict its engine; without one problem.focus is never called.
// The Paper() preset has no trust region and replays the toolbox's run.
//
// Draws are addressed by (seed, stream, iteration, index): the same seed gives the same
// run, whatever the thread count of the objective.
//
//   BayesianOptimization bo(BayesianOptimization::Options::Paper());
//   EstimatorOptions options;  options.seed = 7;
//   EstimateResult result = bo.Estimate(problem, options);
#pragma once

#include <Eigen/Dense>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "estimators/estimator.h"
#include "estimators/gaussian_process.h"
#include "inference/random_stream.h"

namespace glimpse {

class BayesianOptimization final : public Estimator {
 public:
  enum class Acquisition {
    kExpectedImprovement,   // log EI, computed without underflow
    kUpperConfidenceBound,  // mean + kappa sd
  };

  struct Options {
    int initial_points = 0;    // the start and a Latin hypercube; 0 means 2 dim + 2
    // Acquisition-chosen evaluations after the design. A trust region needs a few
    // hundred to collapse to 1e-6; without one each fit costs O(n^3): set fewer.
    int max_iterations = 500;
    Acquisition acquisition = Acquisition::kExpectedImprovement;
    double kappa = 2.576;          // UCB weight of the posterior sd, >= 0
    int candidates = 2000;         // Latin-hypercube candidates per iteration, >= 1
    int refine_candidates = 3;     // best candidates refined by compass search, >= 0
    int refine_evaluations = 100;  // model evaluations per compass search, >= 0
    double ei_tolerance = 1e-6;    // stop when max EI < this x output std; 0: never
    int stall_iterations = 10;     // stop after this many still recommendations; 0: never
    double stall_tolerance = 1e-3;    // "still": moved < this x box width, in (0, 1)
    double non_finite_margin = 0.5;   // of the finite range (or of max(1, |worst|)), > 0
    int hyperparameter_starts = 8;    // random starts of the GP fit, >= 0
    int hyperparameter_searches = 2;  // L-BFGS runs from the best starts, >= 1
    // Model -log(1 + best - y) instead of y. A trajectory log-likelihood spans many
    // orders of magnitude (a cone too small costs millions of nats); the warp keeps
    // the GP's attention on the region near the best, where the decision is made.
    // The Paper() preset turns it off, as the toolbox has none.
    bool warp_outputs = true;

    // A trust region (TuRBO-1, Eriksson et al. 2019): the GP is fitted to the points
    // near a box around the best observation and the next point is chosen inside it.
    // A global GP cannot resolve a likelihood that is a step function with a cliff on
    // one side of its maximiser; a box that halves on failures can, down to any scale.
    // With it the run stops when the box collapses (or on the budget or
    // max_iterations); ei_tolerance and stall_* apply only without it.
    bool trust_region = true;
    // The edge, a fraction of the bounds (the geometric mean over coordinates when
    // anisotropic), in (0, 2]. 2 covers the whole box wherever the centre is, so the
    // first iterations are global BO; TuRBO's 0.8 (for high dimensions) lets a 1-D
    // search lock onto the wrong peak.
    double trust_region_initial_length = 2.0;
    double trust_region_max_length = 2.0;  // edge cap, in [initial, 2]
    // Collapsed (stop, kConverged) when the edge falls below this, in [1e-8, initial].
    double trust_region_min_length = 1e-6;
    int trust_region_success_tolerance = 3;  // successes in a row that double the edge
    int trust_region_failure_tolerance = 0;  // failures in a row that halve it; 0: max(4, dim)
    // A success beats the best observation by more than this x max(1, |best|): a
    // log-likelihood of 2e7 nats carries rounding far above one ulp (a focused
    // engine's value differs from the full one's in the last digits). >= 0.
    double trust_region_improvement = 1e-12;
    // The GP sees the points within trust_region_fit_factor x the box (about its
    // centre), at most trust_region_max_points of them (the nearest), and at least the
    // initial design's count (the nearest, wherever they are). Inputs are rescaled so
    // that the box is the unit box: the GP's length-scale bounds hold at every scale.
    double trust_region_fit_factor = 2.0;  // >= 1
    // Edges in proportion to the GP's length scales (geometric mean: the length), as
    // TuRBO does; false: a cube.
    bool trust_region_anisotropic = true;
    int trust_region_max_points = 100;     // >= 2

    bool IsValid(std::string* why) const;

    // The paper's bayes_opt toolbox settings: UCB with kappa = 2.576, 4 initial points
    // then 45 iterations, no early stop, no trust region; the rest as above.
    static Options Paper();
  };

  BayesianOptimization() = default;
  explicit BayesianOptimization(const Options& options) : options_(options) {}

  std::string name() const override { return "bo"; }
  bool uses_gradient() const override { return false; }
  bool tolerates_noise() const override { return true; }
  const Options& options() const { return options_; }

 private:
  EstimateResult DoEstimate(const EstimationProblem& problem,
                            const EstimatorOptions& options) const override;
  Options options_;
};

}  // namespace glimpse
