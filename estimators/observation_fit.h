// Fitting an agent's observation parameters to a dataset: the glue every front end
// (CLI, examples, benchmarks) shares, so none of them holds an algorithm of its own.
//
// Parameters not estimated are fixed at the dataset's recorded truth, as the paper
// assumes; a dataset that lacks the truth for one of them is an error. The likelihood
// engine is built once for the search box (fixed parameters: a point), and the chosen
// estimator runs on it.
//
//   FitOptions options;  options.parameters = {"r_obs", "theta_obs"};
//   options.bootstrap = true;  // optional: percentile intervals over trajectories
//   FitResult fit = FitObservationModel(data, PaperAgentModel(), options);
#pragma once

#include <map>
#include <memory>
#include <string>
#include <vector>

#include "estimators/bootstrap.h"
#include "estimators/estimator.h"
#include "estimators/uncertainty.h"
#include "inference/trajectory_likelihood.h"

namespace glimpse {

struct FitOptions {
  std::string estimator = "cem";
  std::vector<std::string> parameters = {"r_obs", "theta_obs"};  // to estimate
  // Search bounds by name; missing names use the model's default bounds.
  std::map<std::string, std::pair<double, double>> bounds;
  // Start values by name for estimated parameters; missing names start at the
  // middle of their bounds. Must lie inside the bounds.
  std::map<std::string, double> start;
  EstimatorOptions estimator_options;
  LikelihoodOptions likelihood;
  bool uncertainty = true;  // attach intervals and correlation (estimators/uncertainty.h)
  UncertaintyOptions uncertainty_options;
  // Also attach bootstrap intervals (estimators/bootstrap.h): replicates start at the
  // estimate, with first steps of half the profile interval.
  bool bootstrap = false;
  BootstrapOptions bootstrap_options;
};

struct FitResult {
  std::vector<std::string> names;  // all model parameters
  std::vector<std::string> estimated;
  EstimateResult estimate;
  LikelihoodResult at_estimate;        // the engine's full report at the estimate
  std::map<std::string, double> truth;  // as recorded in the dataset
  // Wall time of each stage and of the whole fit (estimate.summary.wall_seconds is the
  // estimator's alone): an interval search that has to restart far from the
  // estimator's point can cost more than the estimator did.
  double setup_seconds = 0.0;        // building the engine's cache
  double uncertainty_seconds = 0.0;  // intervals, correlation and any restart
  double bootstrap_seconds = 0.0;
  double total_seconds = 0.0;        // setup, estimator, uncertainty and bootstrap
  // > 0 when the full profiles met a point that much more likely (nats) than the
  // estimator's and `estimate` was moved there (estimators/uncertainty.h).
  double profile_improvement = 0.0;
  // Percentile intervals and standard errors over trajectories, in `estimated` order;
  // empty unless FitOptions::bootstrap.
  BootstrapResult bootstrap;
};

// Throws std::invalid_argument naming the parameter for unknown names, a missing truth
// or empty bounds.
FitResult FitObservationModel(std::shared_ptr<const Dataset> data, const AgentModel& model,
                              const FitOptions& options);

// The Objective an estimator sees for `engine`.
Objective LikelihoodObjective(const TrajectoryLikelihood& engine);

}  // namespace glimpse
