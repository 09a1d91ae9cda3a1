// One iteration's model work of Bayesian optimisation (bayesian_optimization.h,
// steps 1 to 3): fit the Gaussian process, recommend the maximiser of its posterior
// mean, choose the next point by the acquisition. Apart from the estimator's loop so
// that the benchmark can time it alone (bayesian_optimization_benchmark) and the tests
// can check the Latin hypercube it draws candidates from.
#pragma once

#include <Eigen/Dense>
#include <cstdint>
#include <optional>

#include "estimators/bayesian_optimization.h"
#include "estimators/gaussian_process.h"
#include "inference/random_stream.h"

namespace glimpse {
namespace internal {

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
