// The cross-entropy method (Rubinstein and Kroese 2004) for maximisation in a box.
//
// Each iteration draws `population` points from independent normals N(mean_k, std_k^2)
// truncated to the bounds, keeps the best elite_fraction of them together with the
// incumbent elites (elitism: on a step-shaped likelihood a lucky plateau must not be
// forgotten), and moves the distribution to the elites' mean and standard deviation,
// smoothed: mean <- a mean_elite + (1 - a) mean, std <- b std_elite + (1 - b) std
// (a = smoothing, b = std_smoothing), with
// std_k floored at min_std_fraction of the bound width and at the distance mean_k just
// moved (drift_floor: the elites of a narrow distribution sit on its leading side, so
// the mean moves about one std an iteration, and a std shrinking meanwhile would freeze
// it on a slope). It stops when every std_k is below tolerance x width (converged),
// when the best value gained at most improvement_tolerance over the last `patience`
// iterations together (a slow steady climb goes on), or on the budget. The estimate
// is the best point evaluated: the objective is exact (or uses common random numbers),
// so the best observation is not a lucky draw of noise.
//
// Draws are addressed by (seed, iteration, sample, coordinate): the same seed gives the
// same run, whatever the thread count of the objective.
#pragma once

#include "estimators/estimator.h"

namespace glimpse {

class CrossEntropyMethod final : public Estimator {
 public:
  struct Options {
    int population = 32;              // points per iteration
    double elite_fraction = 0.2;      // in (0, 1)
    double smoothing = 0.9;           // a for the mean, in (0, 1]
    double initial_std_fraction = 0.3;  // of the bound width
    double min_std_fraction = 1e-6;   // variance floor, of the bound width
    double tolerance = 1e-5;          // converged when every std < tolerance x width
    // Absolute, in nats: far below the 1.92 nats that bound a 95% likelihood interval,
    // so gains smaller than this do not change what the data say, only the budget.
    double improvement_tolerance = 0.05;
    int patience = 12;  // stop when the best gained <= improvement_tolerance in this many
    int max_iterations = 200;
    bool elitism = true;              // keep the previous elites in the selection pool
    // a for the std, in (0, 1]. Slower than the mean's on purpose: the likelihood is a
    // cliff on the small-cone side, and a std that collapses as fast as the mean moves
    // stalls short of the edge in the less sensitive coordinate.
    double std_smoothing = 0.5;
    // Floor each std_k at the distance its mean moved in the iteration (see above):
    // convergence needs the mean to have stopped, not just the std to shrink.
    bool drift_floor = true;

    bool IsValid(std::string* why) const;
  };

  CrossEntropyMethod() = default;
  explicit CrossEntropyMethod(const Options& options) : options_(options) {}

  std::string name() const override { return "cem"; }
  bool uses_gradient() const override { return false; }
  bool tolerates_noise() const override { return true; }
  const Options& options() const { return options_; }

 private:
  EstimateResult DoEstimate(const EstimationProblem& problem,
                            const EstimatorOptions& options) const override;
  Options options_;
};

}  // namespace glimpse
