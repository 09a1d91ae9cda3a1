#include "estimators/profile_estimator.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "inference/profile_likelihood.h"
#include "inference/trajectory_likelihood.h"

namespace glimpse {
namespace {

// Pattern moves after a sweep: at most this many, each twice the last.
constexpr int kMaxPatternDoublings = 10;
// A sweep gains nothing when the log-likelihood rises by less than this fraction of
// its magnitude (at least of 1 nat): rounding, not progress.
constexpr double kNoGain = 1e-12;

}  // namespace

bool ProfileEstimator::Options::IsValid(std::string* why) const {
  if (max_sweeps < 1) return *why = "max_sweeps must be >= 1", false;
  if (!(tolerance > 0.0)) return *why = "tolerance must be > 0", false;
  if (!(line_search_tolerance > 0.0)) return *why = "line_search_tolerance must be > 0", false;
  if (!(threshold_window > 0.0)) return *why = "threshold_window must be > 0", false;
  return true;
}

EstimationProblem LikelihoodProblem(const TrajectoryLikelihood& engine,
                                    std::vector<int> estimated, std::vector<double> lower,
                                    std::vector<double> upper, std::vector<double> start) {
  EstimationProblem problem;
  problem.objective = [&engine](const std::vector<double>& p) {
    return ObjectiveValue{engine.Evaluate(p).log_likelihood, 0.0};
  };
  for (const ParameterSpec& spec : engine.model().observation->parameters())
    problem.names.push_back(spec.name);
  problem.estimated = std::move(estimated);
  problem.lower = std::move(lower);
  problem.upper = std::move(upper);
  problem.start = std::move(start);
  problem.likelihood = &engine;
  return problem;
}

double BrentMaximum(const std::function<double(double)>& f, double lo, double hi,
                    double tolerance, int* evaluations) {
  // Brent (1973), "localmin", on -f: golden-section steps, replaced by the vertex of
  // the parabola through the three best points when that falls well inside the
  // bracket and moves less than half the step before last. The bracket [a, b] ends
  // narrower than 4 tol, so x is within `tolerance` of the bracketed maximum.
  const double golden = 0.5 * (3.0 - std::sqrt(5.0));
  const double tol = 0.25 * tolerance;
  double a = lo, b = hi;
  double x = a + golden * (b - a), w = x, v = x;
  double fx = -f(x), fw = fx, fv = fx;
  ++*evaluations;
  double d = 0.0, e = 0.0;
  while (true) {
    const double m = 0.5 * (a + b);
    if (std::abs(x - m) <= 2.0 * tol - 0.5 * (b - a)) break;
    bool parabolic = false;
    if (std::abs(e) > tol) {
      double r = (x - w) * (fx - fv), q = (x - v) * (fx - fw), p = (x - v) * q - (x - w) * r;
      q = 2.0 * (q - r);
      if (q > 0.0) p = -p;
      q = std::abs(q);
      if (std::abs(p) < std::abs(0.5 * q * e) && p > q * (a - x) && p < q * (b - x)) {
        e = d;
        d = p / q;
        const double u = x + d;
        if (u - a < 2.0 * tol || b - u < 2.0 * tol) d = x < m ? tol : -tol;
        parabolic = true;
      }
    }
    if (!parabolic) {
      e = (x < m ? b : a) - x;
      d = golden * e;
    }
    const double u = std::abs(d) >= tol ? x + d : x + (d > 0.0 ? tol : -tol);
    const double fu = -f(u);
    ++*evaluations;
    if (fu <= fx) {
      (u < x ? b : a) = x;
      v = w, fv = fw, w = x, fw = fx, x = u, fx = fu;
    } else {
      (u < x ? a : b) = u;
      if (fu <= fw || w == x) {
        v = w, fv = fw, w = u, fw = fu;
      } else if (fu <= fv || v == x || v == w) {
        v = u, fv = fu;
      }
    }
  }
  return x;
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
  bool probes_cut = false;  // the budget ran out before every probe was tried
  auto probe = [&]() {
    const size_t dim = problem.estimated.size();
    if (!options_.diagonal_probes || dim < 2 || dim > 3) return false;
    for (double scale : {1e-3, 1e-4, 1e-5, 1e-6}) {
      for (unsigned signs = 0; signs < (1u << dim); ++signs) {
        std::vector<double> p = x;
        for (size_t k = 0; k < dim; ++k) {
          const int i = problem.estimated[k];
          const double step = scale * (problem.upper[i] - problem.lower[i]);
          p[i] = std::clamp(x[i] + ((signs >> k) & 1u ? step : -step), problem.lower[i],
                            problem.upper[i]);
        }
        if (summary.evaluations >= options.max_evaluations) {
          probes_cut = true;
          return false;
        }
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
    const double before_sweep = best;
    double moved = 0.0;
    bool cut_short = false;  // the budget ran out before every parameter was swept
    sweep_start = x;
    std::vector<bool> line_searched(x.size(), false);
    for (int i : problem.estimated) {
      if (summary.evaluations >= options.max_evaluations) {
        cut_short = true;
        break;
      }
      const double lo = problem.lower[i], hi = problem.upper[i], width = hi - lo;
      const double before = x[i];
      if (HasThreshold(engine, i, x)) {
        // One sweep costs about one evaluation.
        x[i] = ExactProfileAround(engine, x, i, lo, hi, options_.threshold_window * width,
                                  &summary.evaluations)
                   .Best();
      } else {
        auto f = [&](double v) {
          std::vector<double> p = x;
          p[i] = v;
          return problem.objective(p).value;
        };
        x[i] = BrentMaximum(f, lo, hi, options_.line_search_tolerance * width,
                            &summary.evaluations);
        line_searched[i] = true;
        // A move within the line search's own resolution is no move.
        if (std::abs(x[i] - before) <= 2.0 * options_.line_search_tolerance * width) {
          continue;
        }
      }
      moved = std::max(moved, std::abs(x[i] - before) / width);
    }
    best = value_at(x);
    // Brent finds a local maximum of its bracket, which on a likelihood with two modes
    // can lie below the point the sweep started from. The exact threshold sweeps never
    // lose (each profile holds its start), so such a sweep keeps their moves and undoes
    // the line searches': one more evaluation, only then. Should that still lose (an
    // objective other than the engine's likelihood), the whole sweep is undone.
    if (best < before_sweep) {
      bool all_undone = true;
      for (int i : problem.estimated) {
        if (line_searched[i]) x[i] = sweep_start[i];
        all_undone = all_undone && x[i] == sweep_start[i];
      }
      best = all_undone ? before_sweep : value_at(x);
      if (best < before_sweep) x = sweep_start, best = before_sweep;
      moved = 0.0;
      for (int i : problem.estimated) {
        const double width = problem.upper[i] - problem.lower[i];
        moved = std::max(moved, std::abs(x[i] - sweep_start[i]) / width);
      }
    }
    // Hooke-Jeeves pattern moves: repeat the sweep's displacement, doubling it while
    // that pays, so a ridge the axes cross at a slant is followed in a few sweeps.
    if (moved > options_.tolerance) {
      std::vector<double> step(x.size(), 0.0);
      for (int i : problem.estimated) step[i] = x[i] - sweep_start[i];
      for (int k = 0; k < kMaxPatternDoublings && summary.evaluations < options.max_evaluations;
           ++k) {
        std::vector<double> p = x;
        for (int i : problem.estimated)
          p[i] = std::clamp(x[i] + step[i], problem.lower[i], problem.upper[i]);
        const double v = value_at(p);
        if (!(v > best)) break;
        x = p, best = v;
        for (double& s : step) s *= 2.0;
      }
    }
    ++summary.iterations;
    std::vector<double> point;
    for (int i : problem.estimated) point.push_back(x[i]);
    summary.trace.push_back({summary.evaluations, best, point});
    if (options.progress) options.progress(summary.iterations, summary.evaluations, best);
    // A sweep that gains nothing has converged even if it moved: the threshold
    // parameters then only drift between midpoints of one flat piece.
    const bool gained = best > before_sweep + kNoGain * std::max(1.0, std::abs(best));
    // A sweep or probes the budget cut short say nothing about convergence.
    if (!cut_short && (moved <= options_.tolerance || !gained) && !probe() && !probes_cut) {
      summary.termination = TerminationType::kConverged;
      summary.message =
          "a full sweep moved no parameter by more than tolerance x width or gained "
          "nothing, and no diagonal probe improved";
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
