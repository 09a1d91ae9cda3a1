// Bayesian optimisation with a Gaussian process (Jones, Schonlau and Welch 1998;
// Srinivas et al. 2010) for maximisation in a box.
//
// The search runs in the unit box u in [0, 1]^d, x = lower + u (upper - lower) for the
// estimated parameters (the others keep problem.start). It evaluates the start and a
// Latin-hypercube design (initial_points in all), then repeats:
//   1. fit a GaussianProcess (Matern 5/2, ARD, hyperparameters by marginal likelihood,
//      warm-started from the previous iteration) to every evaluation so far, with the
//      Monte Carlo standard errors as known noise (variance se^2) and each non-finite
//      value replaced by (worst finite value - non_finite_margin x finite range);
//   2. recommend the maximiser of the posterior mean over the evaluated points, a fresh
//      Latin-hypercube candidate set and the previous recommendation, refined by a
//      compass search on the mean (not the luckiest observation: with a noisy
//      objective that is a lucky draw of noise);
//   3. choose the next point by the acquisition over the candidates, the best few
//      refined by a compass search: log expected improvement over the incumbent (the
//      best posterior mean at an evaluated point), or the upper confidence bound
//      mean + kappa sd;
// until the budget or max_iterations is spent, the largest EI is below ei_tolerance x
// the output standard deviation (kConverged), or the recommendation has moved less than
// stall_tolerance (a fraction of the box, in the max norm) for stall_iterations
// iterations (kNoImprovement). The result is the last recommendation, and its
// log_likelihood is the objective evaluated there (one more evaluation, counted and
// kept in the budget). summary.trace holds, after each iteration, the recommendation
// and its posterior mean. problem.focus is never called: any point of the box may be
// evaluated next.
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
    int max_iterations = 100;  // acquisition-chosen evaluations after the design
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

    bool IsValid(std::string* why) const;

    // The paper's bayes_opt toolbox settings: UCB with kappa = 2.576, 4 initial points
    // then 45 iterations, no early stop; the rest as above.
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

namespace internal {

// log(z Phi(z) + phi(z)) for every finite z, without underflow or cancellation:
// directly for z > -1, by the scaled complementary error function for -25 <= z <= -1,
// and by the asymptotic series 1 - |z| Phi(z) / phi(z) = sum_k (-1)^(k+1) (2k-1)!! /
// z^(2k) below (Ament et al. 2023, "Unexpected improvements to expected improvement").
double LogExpectedImprovementFactor(double z);

// log E[max(f - incumbent, 0)] for f ~ N(mean, sd^2): log sd + the factor at
// z = (mean - incumbent) / sd; log(max(mean - incumbent, 0)) when sd = 0.
double LogExpectedImprovement(double mean, double sd, double incumbent);

// m points of a Latin hypercube in [0, 1]^d (one per row), addressed by (stream, block).
Eigen::MatrixXd LatinHypercube(const RandomStream& rng, uint32_t stream, uint32_t block,
                               int m, int d);

struct Proposal {
  Eigen::VectorXd next;              // where to evaluate, unit box
  Eigen::VectorXd recommendation;    // maximiser of the posterior mean, unit box
  double recommendation_mean = 0.0;  // the posterior mean there, units of y
  double log_max_ei = 0.0;           // log of the largest EI seen / output std
};

// One iteration's model work (the per-iteration overhead the benchmark measures): fit
// gp to x (n x d, unit box), y and noise_var (warm-started from gp's last fit), then
// recommend and choose the next point. nullopt when the GP cannot be fitted.
std::optional<Proposal> ProposeNext(const BayesianOptimization::Options& options,
                                    const RandomStream& rng, uint32_t iteration,
                                    const Eigen::MatrixXd& x, const Eigen::VectorXd& y,
                                    const Eigen::VectorXd& noise_var,
                                    const Eigen::VectorXd* previous_recommendation,
                                    GaussianProcess* gp);

}  // namespace internal
}  // namespace glimpse
