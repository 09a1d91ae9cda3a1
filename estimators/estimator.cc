#include "estimators/estimator.h"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <sstream>
#include <stdexcept>

namespace glimpse {

std::string ToString(TerminationType type) {
  switch (type) {
    case TerminationType::kConverged: return "converged";
    case TerminationType::kNoImprovement: return "no_improvement";
    case TerminationType::kMaxEvaluations: return "max_evaluations";
    case TerminationType::kMaxIterations: return "max_iterations";
    case TerminationType::kFailure: return "failure";
  }
  return "unknown";
}

bool EstimationProblem::IsValid(std::string* why) const {
  const size_t n = names.size();
  if (!objective) return *why = "no objective", false;
  if (lower.size() != n || upper.size() != n || start.size() != n)
    return *why = "lower, upper and start need one entry per parameter", false;
  if (estimated.empty()) return *why = "no parameter to estimate", false;
  for (size_t k = 0; k < estimated.size(); ++k) {
    const int i = estimated[k];
    if (i < 0 || static_cast<size_t>(i) >= n) return *why = "estimated index out of range", false;
    for (size_t m = 0; m < k; ++m)
      if (estimated[m] == i) return *why = names[i] + " is listed twice", false;
    if (!(std::isfinite(lower[i]) && std::isfinite(upper[i]) && lower[i] < upper[i])) {
      std::ostringstream s;
      s << "bounds for " << names[i] << " are [" << lower[i] << ", " << upper[i]
        << "]; need finite lower < upper";
      return *why = s.str(), false;
    }
    if (!(start[i] >= lower[i] && start[i] <= upper[i])) {
      std::ostringstream s;
      s << "start " << names[i] << " = " << start[i] << " is outside [" << lower[i] << ", "
        << upper[i] << "]";
      return *why = s.str(), false;
    }
  }
  for (size_t i = 0; i < n; ++i)
    if (!std::isfinite(start[i])) return *why = "value of " + names[i] + " is not finite", false;
  return true;
}

std::string EstimatorSummary::BriefReport() const {
  char buffer[256];
  std::snprintf(buffer, sizeof buffer,
                "%s: %s after %d iterations, %d evaluations, %.2f s; log-likelihood %.6g -> %.6g",
                estimator.c_str(), ToString(termination).c_str(), iterations, evaluations,
                wall_seconds, initial_value, final_value);
  return buffer;
}

std::string EstimatorSummary::FullReport() const {
  std::ostringstream s;
  s << BriefReport() << "\n"
    << "  why it stopped: " << message << "\n"
    << "  non-finite evaluations: " << non_finite_evaluations << "\n"
    << "  seed: " << seed << "\n";
  return s.str();
}

EstimateResult Estimator::Estimate(const EstimationProblem& problem,
                                   const EstimatorOptions& options) const {
  std::string why;
  if (!problem.IsValid(&why)) throw std::invalid_argument(name() + ": " + why);
  if (needs_likelihood() && problem.likelihood == nullptr)
    throw std::invalid_argument(name() + ": needs the likelihood engine (EstimationProblem::likelihood)");
  if (options.max_evaluations < 1)
    throw std::invalid_argument(name() + ": max_evaluations = " +
                                std::to_string(options.max_evaluations) + "; must be >= 1");
  const auto t0 = std::chrono::steady_clock::now();
  EstimateResult result = DoEstimate(problem, options);
  result.summary.estimator = name();
  result.summary.seed = options.seed;
  result.summary.wall_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return result;
}

}  // namespace glimpse
