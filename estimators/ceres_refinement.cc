#include "estimators/ceres_refinement.h"

#include <ceres/ceres.h>

#include <cmath>
#include <stdexcept>

#include "estimators/profile_estimator.h"
#include "inference/profile_likelihood.h"
#include "inference/smoothed_likelihood.h"

namespace glimpse {
namespace {

// Half-width, as a fraction of the bounds, of the hard-likelihood search around the
// smooth optimum for parameters without thresholds (p_obs).
constexpr double kFinishWindow = 0.02;
// The same for the exact profiles of threshold parameters (r_obs, theta_obs).
constexpr double kThresholdFinishWindow = 0.05;

double Logistic(double u) { return 1.0 / (1.0 + std::exp(-u)); }

// -smoothed log-likelihood per trajectory, in the unconstrained coordinates u.
class SmoothedCost final : public ceres::FirstOrderFunction {
 public:
  // Evaluations stop (Evaluate returns false, which ends the L-BFGS stage) once
  // *evaluations reaches limit. Non-finite values are counted in *non_finite.
  SmoothedCost(const SmoothedLikelihood& smooth, const EstimationProblem& problem,
               double temperature, double scale, int* evaluations, int limit,
               int* non_finite = nullptr)
      : smooth_(smooth), problem_(problem), temperature_(temperature), scale_(scale),
        evaluations_(evaluations), limit_(limit), non_finite_(non_finite) {}

  std::vector<double> Full(const double* u) const {
    std::vector<double> x = problem_.start;
    for (size_t k = 0; k < problem_.estimated.size(); ++k) {
      const int i = problem_.estimated[k];
      x[i] = problem_.lower[i] + (problem_.upper[i] - problem_.lower[i]) * Logistic(u[k]);
    }
    return x;
  }

  bool Evaluate(const double* u, double* cost, double* gradient) const override {
    if (*evaluations_ >= limit_) return false;
    const std::vector<double> x = Full(u);
    const SmoothedValue v = smooth_.Evaluate(x, temperature_);
    ++*evaluations_;
    if (!std::isfinite(v.value)) {
      if (non_finite_) ++*non_finite_;
      return false;
    }
    *cost = -v.value * scale_;
    if (best_u_.empty() || *cost < best_cost_) {
      best_cost_ = *cost;
      best_u_.assign(u, u + problem_.estimated.size());
    }
    if (gradient) {
      for (size_t k = 0; k < problem_.estimated.size(); ++k) {
        const int i = problem_.estimated[k];
        const double s = Logistic(u[k]);
        const double dx_du = (problem_.upper[i] - problem_.lower[i]) * s * (1.0 - s);
        gradient[k] = -v.gradient[i] * dx_du * scale_;
      }
    }
    return true;
  }
  int NumParameters() const override { return static_cast<int>(problem_.estimated.size()); }

  // The lowest-cost point evaluated so far (empty before any finite evaluation). Ceres
  // leaves the parameters where a stage started when it ends in FAILURE, as a stage
  // cut off by the budget does (Evaluate returns false): this keeps its progress.
  const std::vector<double>& best_u() const { return best_u_; }

 private:
  const SmoothedLikelihood& smooth_;
  const EstimationProblem& problem_;
  double temperature_, scale_;
  int* evaluations_;
  int limit_;
  int* non_finite_;
  mutable double best_cost_ = 0.0;
  mutable std::vector<double> best_u_;
};

// The estimator's termination for the last L-BFGS stage's. On FAILURE (a numerical
// failure: the line search found no valid step, or the cost could not be evaluated,
// as when the budget runs out) Ceres leaves the stage's parameters where it started;
// the stage then continues from the best point it evaluated (SmoothedCost::best_u).
TerminationType FromCeres(ceres::TerminationType type) {
  switch (type) {
    case ceres::CONVERGENCE:
    case ceres::USER_SUCCESS: return TerminationType::kConverged;
    case ceres::NO_CONVERGENCE: return TerminationType::kMaxIterations;
    case ceres::FAILURE:
    case ceres::USER_FAILURE: return TerminationType::kFailure;
  }
  return TerminationType::kFailure;
}

}  // namespace

bool CeresRefinement::Options::IsValid(std::string* why) const {
  if (!(initial_temperature > 0.0 && std::isfinite(initial_temperature)))
    return *why = "initial_temperature must be finite and > 0", false;
  if (!(final_temperature > 0.0 && final_temperature <= initial_temperature))
    return *why = "final_temperature must be in (0, initial_temperature]", false;
  if (!(anneal_factor > 1.0)) return *why = "anneal_factor must be > 1", false;
  if (max_iterations_per_stage < 1) return *why = "max_iterations_per_stage must be >= 1", false;
  return true;
}

EstimateResult CeresRefinement::DoEstimate(const EstimationProblem& problem,
                                           const EstimatorOptions& options) const {
  std::string why;
  if (!options_.IsValid(&why)) throw std::invalid_argument("ceres: " + why);
  const SmoothedLikelihood smooth(*problem.likelihood);
  EstimateResult result;
  EstimatorSummary& summary = result.summary;
  summary.initial_value = problem.objective(problem.start).value;
  ++summary.evaluations;
  if (!std::isfinite(summary.initial_value)) ++summary.non_finite_evaluations;

  // Start inside the open box: logistic^-1 of the start, nudged off the bounds.
  const size_t dim = problem.estimated.size();
  std::vector<double> u(dim);
  for (size_t k = 0; k < dim; ++k) {
    const int i = problem.estimated[k];
    const double f = (problem.start[i] - problem.lower[i]) / (problem.upper[i] - problem.lower[i]);
    const double c = std::clamp(f, 1e-9, 1.0 - 1e-9);
    u[k] = std::log(c / (1.0 - c));
  }
  const double scale = 1.0 / static_cast<double>(problem.likelihood->data().num_steps());
  std::string stages;
  int smooth_evaluations = 0, smooth_non_finite = 0;
  ceres::TerminationType last = ceres::FAILURE;
  std::string last_message;
  // The budget counts hard and smooth evaluations alike; one hard evaluation per stage
  // and the final one are kept back.
  const int budget = options.max_evaluations;
  auto used = [&] { return summary.evaluations + smooth_evaluations; };
  bool out_of_budget = false;
  for (double t = options_.initial_temperature;;) {
    const int smooth_limit = budget - summary.evaluations - 2;
    if (smooth_evaluations >= smooth_limit) {
      out_of_budget = true;
      break;
    }
    auto* cost = new SmoothedCost(smooth, problem, t, scale, &smooth_evaluations, smooth_limit,
                                  &smooth_non_finite);
    ceres::GradientProblem gradient_problem(cost);  // takes ownership
    ceres::GradientProblemSolver::Options solver;
    solver.line_search_direction_type = ceres::LBFGS;
    solver.max_num_iterations = options_.max_iterations_per_stage;
    solver.logging_type = ceres::SILENT;
    solver.function_tolerance = 1e-12;
    solver.gradient_tolerance = 1e-14;
    solver.parameter_tolerance = 1e-12;
    ceres::GradientProblemSolver::Summary s;
    const std::vector<double> stage_start = u;
    ceres::Solve(solver, gradient_problem, u.data(), &s);
    const bool kept_best = !s.IsSolutionUsable() && !cost->best_u().empty() && u == stage_start;
    if (kept_best) u = cost->best_u();
    ++summary.iterations;
    last = s.termination_type;
    last_message = s.message;
    const std::vector<double> x = cost->Full(u.data());
    std::vector<double> point;
    for (int i : problem.estimated) point.push_back(x[i]);
    const double hard = problem.objective(x).value;
    ++summary.evaluations;
    if (!std::isfinite(hard)) ++summary.non_finite_evaluations;
    summary.trace.push_back({summary.evaluations + smooth_evaluations, hard, point});
    if (options.progress) options.progress(summary.iterations, summary.evaluations, hard);
    stages += (stages.empty() ? "" : "; ") + std::string("T=") + std::to_string(t) + ": " +
              ceres::TerminationTypeToString(s.termination_type) +
              (kept_best ? " (kept its best point)" : "");
    if (t <= options_.final_temperature * (1.0 + 1e-12)) break;
    t = std::max(t / options_.anneal_factor, options_.final_temperature);
  }
  result.params = SmoothedCost(smooth, problem, options_.final_temperature, scale,
                               &smooth_evaluations, 0).Full(u.data());
  // Why it stopped is why the last stage stopped, the one whose point is returned.
  summary.termination = FromCeres(last);
  summary.message = "annealed L-BFGS (" + stages + ")";
  if (summary.iterations > 0 && smooth_evaluations > 0 && smooth_non_finite == smooth_evaluations)
    summary.message += "; every smoothed-likelihood evaluation was non-finite";
  else if (last == ceres::NO_CONVERGENCE)
    summary.message += "; the last stage reached max_iterations_per_stage = " +
                       std::to_string(options_.max_iterations_per_stage);
  else if (summary.termination == TerminationType::kFailure)
    summary.message += "; the last stage failed: " + last_message;
  summary.evaluations += smooth_evaluations;
  summary.non_finite_evaluations += smooth_non_finite;
  smooth_evaluations = 0;

  // The hard finish needs room for a few sweeps; without it, stop at the budget.
  constexpr int kFinishBudget = 10;
  if (out_of_budget || used() + kFinishBudget >= budget) {
    summary.termination = TerminationType::kMaxEvaluations;
    summary.message += "; stopped at max_evaluations = " + std::to_string(budget) +
                       (options_.finish_on_hard ? ", before the hard finish" : "");
  } else if (options_.finish_on_hard) {
    // Exact sweeps on the hard likelihood around the smooth optimum: Brent's line
    // search within kFinishWindow for parameters without thresholds (p_obs); exact
    // profiles for the others, over kThresholdFinishWindow of the box, widened while
    // the best piece reaches the window's edge (a sweep over the whole box costs one
    // update per crossing in it, most of a chain's time).
    EstimationProblem finish = problem;
    finish.start = result.params;
    for (int i : problem.estimated) {
      if (HasThreshold(*problem.likelihood, i, result.params)) continue;
      const double w = kFinishWindow * (problem.upper[i] - problem.lower[i]);
      finish.lower[i] = std::max(problem.lower[i], result.params[i] - w);
      finish.upper[i] = std::min(problem.upper[i], result.params[i] + w);
    }
    EstimatorOptions rest = options;
    rest.max_evaluations = budget - used() - 1;
    ProfileEstimator::Options sweeps;
    sweeps.threshold_window = kThresholdFinishWindow;
    const EstimateResult hard = ProfileEstimator(sweeps).Estimate(finish, rest);
    result.params = hard.params;
    summary.evaluations += hard.summary.evaluations;
    summary.non_finite_evaluations += hard.summary.non_finite_evaluations;
    summary.message += "; then exact sweeps on the hard likelihood: " + hard.summary.message;
  }
  result.log_likelihood = problem.objective(result.params).value;
  ++summary.evaluations;
  if (!std::isfinite(result.log_likelihood)) ++summary.non_finite_evaluations;
  // Never worse than the start on the reported (hard) objective: the smooth optimum can
  // sit lower on the hard likelihood than a start already on its maximum (a chain's
  // first estimator). Without the hard finish the caller asked for the smooth optimum
  // itself, which a few temperatures off the cone's cliff is far down the hard one.
  if (options_.finish_on_hard && !(result.log_likelihood >= summary.initial_value) &&
      !std::isnan(summary.initial_value)) {
    if (std::isfinite(summary.initial_value))
      summary.message += "; the result was no better than the start on the hard likelihood, "
                         "so the start is returned";
    result.params = problem.start;
    result.log_likelihood = summary.initial_value;
  }
  if (!std::isfinite(result.log_likelihood)) {
    summary.termination = TerminationType::kFailure;
    summary.message += "; the objective was non-finite at the start and at the result";
  }
  summary.final_value = result.log_likelihood;
  return result;
}

}  // namespace glimpse
