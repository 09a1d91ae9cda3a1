// One interface for every estimator (Drake's SolverInterface; Ceres' Options/Summary).
//
// An Objective maps a full parameter vector (in the observation model's order) to a
// log-likelihood, natural log, higher is better, with the standard error of its Monte
// Carlo part (0 when exact). An estimator searches the parameters named in `estimated`
// inside `bounds`, holding the others at `fixed` values, and returns an Estimate with a
// Summary that says what happened and why it stopped.
//
//   auto estimator = MakeEstimator("cem");
//   EstimationProblem problem{objective, names, {0, 1}, lower, upper, start};
//   EstimatorOptions options;  options.seed = 3;
//   EstimateResult result = estimator->Estimate(problem, options);
//   std::cout << result.summary.BriefReport();
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <utility>
#include <vector>

namespace glimpse {

class TrajectoryLikelihood;

struct ObjectiveValue {
  double value = 0.0;           // log-likelihood; -inf allowed (counted, never thrown)
  double standard_error = 0.0;  // 0 when exact
};

using Objective = std::function<ObjectiveValue(const std::vector<double>& params)>;

struct EstimationProblem {
  Objective objective;
  std::vector<std::string> names;  // every parameter of the model, in order
  std::vector<int> estimated;      // indices into names of the parameters searched
  std::vector<double> lower;       // bounds for every parameter (fixed ones ignored)
  std::vector<double> upper;
  std::vector<double> start;       // full vector: fixed values, and a start for the rest
  // Optional. An estimator may call focus(lower, upper) (full vectors) to announce
  // that every later evaluation lies inside that box; the objective may use it to go
  // faster (the likelihood engine drops candidates that box cannot detect).
  std::function<void(const std::vector<double>&, const std::vector<double>&)> focus;
  // Optional: the likelihood engine behind `objective`, for estimators that exploit
  // its structure (the exact profile, the smoothed Ceres refinement). Not owned.
  const TrajectoryLikelihood* likelihood = nullptr;

  // Names the violated constraint: empty bounds, a start outside them, no parameter.
  bool IsValid(std::string* why) const;
};

struct EstimatorOptions {
  uint64_t seed = 1;           // every random choice an estimator makes
  // The evaluation budget. CEM and BO never pass it; the profile sweeps (and Ceres's
  // hard finish, which runs them) check it between line searches and may pass it by
  // the one under way, tens of evaluations, and Ceres by its final evaluation of the
  // result.
  int max_evaluations = 2000;
  // Called after each iteration with (iteration, evaluations, best value); may be empty.
  std::function<void(int, int, double)> progress;
};

enum class TerminationType {
  kConverged,          // the search distribution collapsed below the tolerance
  kNoImprovement,      // the best value stopped improving for `patience` iterations
  kMaxEvaluations,     // the evaluation budget ran out
  kMaxIterations,
  kFailure,            // every evaluation non-finite, or a numerical failure (see message)
};

std::string ToString(TerminationType type);

struct TracePoint {
  int evaluations = 0;
  double best_value = 0.0;
  std::vector<double> best_point;  // estimated parameters only
};

struct EstimatorSummary {
  std::string estimator;
  TerminationType termination = TerminationType::kFailure;
  std::string message;
  int iterations = 0;
  int evaluations = 0;
  int non_finite_evaluations = 0;
  double initial_value = 0.0;  // objective at the start point
  double final_value = 0.0;
  double wall_seconds = 0.0;
  uint64_t seed = 0;
  // One point an iteration: the best value so far (CEM, BO, profile) or the stage's
  // value on the hard likelihood (Ceres); a chain appends the second stage's points.
  std::vector<TracePoint> trace;

  std::string BriefReport() const;
  std::string FullReport() const;
};

struct EstimateResult {
  std::vector<double> params;  // full vector: estimate where estimated, fixed elsewhere
  double log_likelihood = 0.0;
  EstimatorSummary summary;
  // 95% intervals for the estimated parameters (in `estimated` order) and their
  // correlation matrix, when computed (see estimators/uncertainty.h); empty otherwise.
  std::vector<std::pair<double, double>> intervals;
  std::vector<std::vector<double>> correlation;
  std::vector<double> standard_errors, sandwich_standard_errors;  // Hessian; NaN for thresholds
  std::string interval_method;
};

class Estimator {
 public:
  virtual ~Estimator() = default;
  virtual std::string name() const = 0;
  virtual bool uses_gradient() const = 0;
  virtual bool tolerates_noise() const = 0;
  // Whether EstimationProblem::likelihood must be set.
  virtual bool needs_likelihood() const { return false; }

  // Validates the problem and options (throws std::invalid_argument naming the fault),
  // then runs DoEstimate and fills in timing.
  EstimateResult Estimate(const EstimationProblem& problem,
                          const EstimatorOptions& options) const;

 private:
  // Essential: the search itself.
  virtual EstimateResult DoEstimate(const EstimationProblem& problem,
                                    const EstimatorOptions& options) const = 0;
};

// The fixed table of estimators; throws std::invalid_argument listing KnownEstimators()
// for an unknown name.
std::unique_ptr<Estimator> MakeEstimator(const std::string& name);
std::vector<std::string> KnownEstimators();

// One of KnownEstimators() configured for its place in a chain "a+b": the global stage
// (a) only has to bring the local one (b) near. MakeEstimator("a+b") chains exactly
// MakeChainStage("a", kGlobal) and MakeChainStage("b", kLocal); kAlone is
// MakeEstimator("a"). Returns nullptr for an unknown name.
enum class ChainRole { kAlone, kGlobal, kLocal };
std::unique_ptr<Estimator> MakeChainStage(const std::string& name, ChainRole role);

}  // namespace glimpse
