// Local refinement on the smoothed likelihood with Ceres (GradientProblem, L-BFGS).
//
// The hard cone makes the log-likelihood a step function with zero gradient almost
// everywhere; SmoothedLikelihood (inference/smoothed_likelihood.h) replaces it by a
// smooth function of every parameter at a temperature. This estimator maximises it
// with Ceres' L-BFGS, each estimated parameter x in [lo, hi] reparameterised as
// x = lo + (hi - lo) logistic(u) so bounds can never be crossed, and anneals the
// temperature from initial_temperature down to final_temperature by anneal_factor,
// warm-starting each stage. Smoothing moves the optimum by about the temperature, so
// it finishes on the hard likelihood (finish_on_hard): exact profile sweeps for the
// parameters with membership thresholds, Brent's line search within 2% of the bounds
// around the smooth optimum for the others; with it, the result is never worse than the
// start on the hard likelihood (the start comes back, and the message says so). The
// reported log-likelihood is always the hard one, from EstimationProblem::objective.
// The termination is the last L-BFGS stage's (converged, out of iterations, failed).
#pragma once

#include "estimators/estimator.h"

namespace glimpse {

class CeresRefinement final : public Estimator {
 public:
  struct Options {
    double initial_temperature = 0.02;  // 2 world units in range, 0.02 rad in angle
    double final_temperature = 0.0005;
    double anneal_factor = 4.0;         // temperature divided by this per stage
    int max_iterations_per_stage = 60;  // L-BFGS iterations
    bool finish_on_hard = true;
    bool IsValid(std::string* why) const;
  };

  CeresRefinement() = default;
  explicit CeresRefinement(const Options& options) : options_(options) {}

  std::string name() const override { return "ceres"; }
  bool uses_gradient() const override { return true; }
  bool tolerates_noise() const override { return false; }
  bool needs_likelihood() const override { return true; }

 private:
  EstimateResult DoEstimate(const EstimationProblem& problem,
                            const EstimatorOptions& options) const override;
  Options options_;
};

}  // namespace glimpse
