#include "estimators/cross_entropy_method.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <stdexcept>

#include "inference/random_stream.h"

namespace glimpse {
namespace {

// Samples are truncated to mean +/- kFocusSigmas std (and the bounds); the box is
// announced to the objective through EstimationProblem::focus. The mass cut is 2e-9.
constexpr double kFocusSigmas = 6.0;

struct Sample {
  std::vector<double> x;  // estimated coordinates
  double value = -std::numeric_limits<double>::infinity();
};

// A normal draw truncated to [lo, hi] by resampling (at most 16 tries, then clamping).
double TruncatedNormal(const RandomStream& rng, uint32_t iteration, uint32_t sample,
                       uint32_t coordinate, double mean, double std, double lo, double hi) {
  for (uint32_t attempt = 0; attempt < 16; ++attempt) {
    const auto u = rng.Uniforms(iteration, sample, coordinate * 16 + attempt);
    const double z = std::sqrt(-2.0 * std::log(u[0])) * std::cos(2.0 * 3.141592653589793 * u[1]);
    const double x = mean + std * z;
    if (x >= lo && x <= hi) return x;
  }
  return std::clamp(mean, lo, hi);
}

}  // namespace

bool CrossEntropyMethod::Options::IsValid(std::string* why) const {
  auto fail = [why](const std::string& m) { return *why = m, false; };
  if (population < 2) return fail("population = " + std::to_string(population) + "; must be >= 2");
  if (!(elite_fraction > 0.0 && elite_fraction < 1.0))
    return fail("elite_fraction = " + std::to_string(elite_fraction) + "; must be in (0, 1)");
  if (!(smoothing > 0.0 && smoothing <= 1.0))
    return fail("smoothing = " + std::to_string(smoothing) + "; must be in (0, 1]");
  if (!(initial_std_fraction > 0.0 && std::isfinite(initial_std_fraction)))
    return fail("initial_std_fraction = " + std::to_string(initial_std_fraction) +
                "; must be finite and > 0");
  if (!(tolerance > 0.0)) return fail("tolerance must be > 0");
  // The floor must lie under the convergence test, or every std stays above it.
  if (!(min_std_fraction >= 0.0 && min_std_fraction < tolerance))
    return fail("min_std_fraction = " + std::to_string(min_std_fraction) +
                "; must be in [0, tolerance)");
  if (!(improvement_tolerance >= 0.0 && std::isfinite(improvement_tolerance)))
    return fail("improvement_tolerance = " + std::to_string(improvement_tolerance) +
                "; must be finite and >= 0");
  if (!(std_smoothing > 0.0 && std_smoothing <= 1.0))
    return fail("std_smoothing = " + std::to_string(std_smoothing) + "; must be in (0, 1]");
  if (patience < 1) return fail("patience must be >= 1");
  if (max_iterations < 1) return fail("max_iterations must be >= 1");
  return true;
}

EstimateResult CrossEntropyMethod::DoEstimate(const EstimationProblem& problem,
                                              const EstimatorOptions& options) const {
  std::string why;
  if (!options_.IsValid(&why)) throw std::invalid_argument("cem: " + why);
  const Options& o = options_;
  const size_t dim = problem.estimated.size();
  const RandomStream rng(options.seed, RandomStream::Purpose::kEstimator);
  std::vector<double> mean(dim), std(dim), width(dim), lo(dim), hi(dim);
  for (size_t k = 0; k < dim; ++k) {
    const int i = problem.estimated[k];
    lo[k] = problem.lower[i];
    hi[k] = problem.upper[i];
    width[k] = hi[k] - lo[k];
    mean[k] = problem.start[i];
    std[k] = o.initial_std_fraction * width[k];
  }
  auto full = [&](const std::vector<double>& x) {
    std::vector<double> p = problem.start;
    for (size_t k = 0; k < dim; ++k) p[problem.estimated[k]] = x[k];
    return p;
  };

  EstimateResult result;
  EstimatorSummary& summary = result.summary;
  auto evaluate = [&](const std::vector<double>& x) {
    const double v = problem.objective(full(x)).value;
    ++summary.evaluations;
    if (!std::isfinite(v)) {
      ++summary.non_finite_evaluations;
      return -std::numeric_limits<double>::infinity();
    }
    return v;
  };

  Sample best{mean, evaluate(mean)};
  summary.initial_value = best.value;
  const int n_elite = std::max(1, static_cast<int>(std::round(o.elite_fraction * o.population)));
  std::vector<Sample> elites{best};
  // best_values[n]: the best value after n iterations (0: the start). The run stops
  // when the best gained at most improvement_tolerance over the last `patience`
  // iterations, in total: a run that gains a little every iteration, each step below
  // the tolerance, is still climbing and must go on.
  std::vector<double> best_values{best.value};
  summary.termination = TerminationType::kMaxIterations;
  summary.message = "reached max_iterations = " + std::to_string(o.max_iterations);
  for (int it = 0; it < o.max_iterations; ++it) {
    if (summary.evaluations + o.population > options.max_evaluations) {
      summary.termination = TerminationType::kMaxEvaluations;
      summary.message = "the next iteration would exceed max_evaluations = " +
                        std::to_string(options.max_evaluations);
      break;
    }
    std::vector<double> focus_lo(dim), focus_hi(dim);
    for (size_t k = 0; k < dim; ++k) {
      focus_lo[k] = std::clamp(mean[k] - kFocusSigmas * std[k], lo[k], hi[k]);
      focus_hi[k] = std::clamp(mean[k] + kFocusSigmas * std[k], lo[k], hi[k]);
    }
    if (problem.focus) {
      std::vector<double> flo = problem.lower, fhi = problem.upper;
      for (size_t k = 0; k < dim; ++k) {
        flo[problem.estimated[k]] = focus_lo[k];
        fhi[problem.estimated[k]] = focus_hi[k];
      }
      problem.focus(flo, fhi);
    }
    std::vector<Sample> pool = o.elitism ? elites : std::vector<Sample>{};
    for (int s = 0; s < o.population; ++s) {
      Sample p;
      p.x.resize(dim);
      for (size_t k = 0; k < dim; ++k)
        p.x[k] = TruncatedNormal(rng, static_cast<uint32_t>(it), static_cast<uint32_t>(s),
                                 static_cast<uint32_t>(k), mean[k], std[k], focus_lo[k],
                                 focus_hi[k]);
      p.value = evaluate(p.x);
      pool.push_back(std::move(p));
    }
    // Stable order so ties resolve the same way on every run.
    std::stable_sort(pool.begin(), pool.end(),
                     [](const Sample& a, const Sample& b) { return a.value > b.value; });
    pool.resize(std::min<size_t>(pool.size(), n_elite));
    elites = pool;
    ++summary.iterations;

    if (elites.front().value > best.value) best = elites.front();
    best_values.push_back(best.value);

    bool converged = true;
    for (size_t k = 0; k < dim; ++k) {
      double m = 0.0;
      for (const Sample& e : elites) m += e.x[k];
      m /= elites.size();
      double v = 0.0;
      for (const Sample& e : elites) v += (e.x[k] - m) * (e.x[k] - m);
      const double s = std::sqrt(v / elites.size());
      const double moved = o.smoothing * (m - mean[k]);
      mean[k] += moved;
      std[k] = std::max(o.std_smoothing * s + (1.0 - o.std_smoothing) * std[k],
                        o.min_std_fraction * width[k]);
      // A mean still travelling keeps its std at least as wide as the last step: the
      // elites of a narrow distribution sit on its leading side, so the mean can move
      // about one std per iteration, and a std that shrinks geometrically meanwhile
      // freezes it short of the optimum along a smooth coordinate (p_obs in a joint fit).
      if (o.drift_floor) std[k] = std::max(std[k], std::abs(moved));
      converged = converged && std[k] < o.tolerance * width[k];
    }
    summary.trace.push_back({summary.evaluations, best.value, best.x});
    if (options.progress) options.progress(summary.iterations, summary.evaluations, best.value);
    if (!std::isfinite(best.value) && it + 1 >= o.patience) {
      summary.termination = TerminationType::kFailure;
      summary.message = "every evaluation was non-finite";
      break;
    }
    if (converged) {
      summary.termination = TerminationType::kConverged;
      summary.message = "every std below tolerance x bound width";
      break;
    }
    if (summary.iterations >= o.patience &&
        !(best.value > best_values[summary.iterations - o.patience] + o.improvement_tolerance)) {
      summary.termination = TerminationType::kNoImprovement;
      summary.message = "best value gained at most " + std::to_string(o.improvement_tolerance) +
                        " nats over the last " + std::to_string(o.patience) + " iterations";
      break;
    }
  }
  result.params = full(best.x);
  result.log_likelihood = best.value;
  summary.final_value = best.value;
  return result;
}

}  // namespace glimpse
