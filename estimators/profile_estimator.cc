#include "estimators/profile_estimator.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "inference/profile_likelihood.h"

namespace glimpse {

bool ProfileEstimator::Options::IsValid(std::string* why) const {
  if (max_sweeps < 1) return *why = "max_sweeps must be >= 1", false;
  if (!(tolerance > 0.0)) return *why = "tolerance must be > 0", false;
  if (!(golden_tolerance > 0.0)) return *why = "golden_tolerance must be > 0", false;
  return true;
}

double GoldenSectionMaximum(const std::function<double(double)>& f, double lo, double hi,
                            double tolerance, int* evaluations) {
  const double g = 0.5 * (std::sqrt(5.0) - 1.0);
  double a = lo, b = hi, c = b - g * (b - a), d = a + g * (b - a);
  double fc = f(c), fd = f(d);
  *evaluations += 2;
  while (b - a > tolerance) {
    if (fc >= fd) {
      b = d, d = c, fd = fc, c = b - g * (b - a), fc = f(c);
    } else {
      a = c, c = d, fc = fd, d = a + g * (b - a), fd = f(d);
    }
    ++*evaluations;
  }
  return fc >= fd ? c : d;
}

EstimateResult ProfileEstimator::DoEstimate(const EstimationProblem& problem,
                                            const EstimatorOptions& options) const {
  std::string why;
  if (!options_.IsValid(&why)) throw std::invalid_argument("profile: " + why);
  const TrajectoryLikelihood& engine = *problem.likelihood;
  std::vector<double> x = problem.start;
  EstimateResult result;
  EstimatorSummary& summary = result.summary;
  auto value_at = [&](const std::vector<double>& p) {
    ++summary.evaluations;
    const double v = problem.objective(p).value;
    if (!std::isfinite(v)) ++summary.non_finite_evaluations;
    return v;
  };
  summary.initial_value = value_at(x);
  double best = summary.initial_value;
  summary.termination = TerminationType::kMaxIterations;
  summary.message = "reached max_sweeps = " + std::to_string(options_.max_sweeps);
  // Diagonal probes for when the sweeps stop moving: coordinate steps cannot follow
  // the ridge that couples r_obs and theta_obs at the cone's corner, joint ones can.
  auto probe = [&]() {
    const size_t dim = problem.estimated.size();
    if (dim < 2 || dim > 3) return false;
    for (double scale : {1e-3, 1e-4, 1e-5, 1e-6}) {
      for (unsigned signs = 0; signs < (1u << dim); ++signs) {
        std::vector<double> p = x;
        for (size_t k = 0; k < dim; ++k) {
          const int i = problem.estimated[k];
          const double step = scale * (problem.upper[i] - problem.lower[i]);
          p[i] = std::clamp(x[i] + ((signs >> k) & 1u ? step : -step), problem.lower[i],
                            problem.upper[i]);
        }
        if (summary.evaluations >= options.max_evaluations) return false;
        const double v = value_at(p);
        if (v > best) {
          x = p;
          best = v;
          return true;
        }
      }
    }
    return false;
  };
  std::vector<double> sweep_start = x;
  for (int sweep = 0; sweep < options_.max_sweeps; ++sweep) {
    double moved = 0.0;
    sweep_start = x;
    for (int i : problem.estimated) {
      if (summary.evaluations >= options.max_evaluations) break;
      const double lo = problem.lower[i], hi = problem.upper[i], width = hi - lo;
      const double before = x[i];
      if (HasThreshold(engine, i, x)) {
        x[i] = ExactProfile(engine, x, i, lo, hi).Best();
        ++summary.evaluations;  // one sweep costs about one evaluation
      } else {
        auto f = [&](double v) {
          std::vector<double> p = x;
          p[i] = v;
          return problem.objective(p).value;
        };
        x[i] = GoldenSectionMaximum(f, lo, hi, options_.golden_tolerance * width,
                                    &summary.evaluations);
      }
      moved = std::max(moved, std::abs(x[i] - before) / width);
    }
    best = value_at(x);
    // Hooke-Jeeves pattern move: repeat the sweep's displacement if it pays.
    if (moved > options_.tolerance && summary.evaluations < options.max_evaluations) {
      std::vector<double> p = x;
      for (int i : problem.estimated)
        p[i] = std::clamp(2.0 * x[i] - sweep_start[i], problem.lower[i], problem.upper[i]);
      const double v = value_at(p);
      if (v > best) x = p, best = v;
    }
    ++summary.iterations;
    std::vector<double> point;
    for (int i : problem.estimated) point.push_back(x[i]);
    summary.trace.push_back({summary.evaluations, best, point});
    if (options.progress) options.progress(summary.iterations, summary.evaluations, best);
    if (moved <= options_.tolerance && !probe()) {
      summary.termination = TerminationType::kConverged;
      summary.message =
          "a full sweep moved no parameter by more than tolerance x width, and no "
          "diagonal probe improved";
      break;
    }
    if (summary.evaluations >= options.max_evaluations) {
      summary.termination = TerminationType::kMaxEvaluations;
      summary.message = "reached max_evaluations = " + std::to_string(options.max_evaluations);
      break;
    }
  }
  result.params = x;
  result.log_likelihood = best;
  summary.final_value = best;
  return result;
}

}  // namespace glimpse
