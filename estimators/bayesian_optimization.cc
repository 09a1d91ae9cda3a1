#include "estimators/bayesian_optimization.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numeric>
#include <stdexcept>
#include <utility>
#include <vector>

#include "estimators/bayesian_optimization_proposal.h"
#include "estimators/trust_region.h"
#include "models/error_text.h"

namespace glimpse {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// Addresses (the "trajectory" field) of the estimator's draws in the kEstimator stream;
// the GP's starts use their own (gaussian_process.cc).
constexpr uint32_t kDesignStream = 0x424F0001u;     // "BO" 1: the initial design
// 0x424F0002u (candidates) is the proposal's (bayesian_optimization_proposal.cc).
constexpr uint32_t kFallbackStream = 0x424F0003u;   // uniform points while none is finite

// The trust region's box: at most this ratio between its longest and shortest edge
// (log), and announced to problem.focus kFocusExpansion times larger, again when it
// has left that box (then grown to cover both: a move need not rebuild the engine) or
// halved in every coordinate since (each announcement may rebuild the objective's
// engine). 1e6: a smooth parameter (p_obs) beside two cliff-bound ones (r_obs,
// theta_obs) needs an edge some 1e5 times theirs near the end.
constexpr double kLogMaxAspect = 13.815510557964274;  // log(1e6)
constexpr double kFocusExpansion = 4.0;
// The smallest trust_region_min_length: with edges up to 1e6 apart the shortest in 3-D
// is then still 1e-10, some 1e5 ulps of the unit box.
constexpr double kMinTrustRegionLength = 1e-8;

std::string Format(const char* format, double a, double b = 0.0) {
  char buffer[160];
  std::snprintf(buffer, sizeof buffer, format, a, b);
  return buffer;
}

}  // namespace


bool BayesianOptimization::Options::IsValid(std::string* why) const {
  auto fail = [why](const std::string& m) { return *why = m, false; };
  auto integer = [](const char* name, int v, const char* rule) {
    return std::string(name) + " = " + ShownNumber(v) + "; " + rule;
  };
  if (initial_points < 0)
    return fail(integer("initial_points", initial_points, "must be >= 0 (0: 2 dim + 2)"));
  if (max_iterations < 0)
    return fail(integer("max_iterations", max_iterations, "must be >= 0"));
  if (acquisition != Acquisition::kExpectedImprovement &&
      acquisition != Acquisition::kUpperConfidenceBound)
    return fail(integer("acquisition", static_cast<int>(acquisition),
                        "must be kExpectedImprovement or kUpperConfidenceBound"));
  if (!(std::isfinite(kappa) && kappa >= 0.0))
    return fail(Format("kappa = %g; must be finite and >= 0", kappa));
  if (candidates < 1) return fail(integer("candidates", candidates, "must be >= 1"));
  if (refine_candidates < 0)
    return fail(integer("refine_candidates", refine_candidates, "must be >= 0"));
  if (refine_evaluations < 0)
    return fail(integer("refine_evaluations", refine_evaluations, "must be >= 0"));
  if (!(std::isfinite(ei_tolerance) && ei_tolerance >= 0.0))
    return fail(Format("ei_tolerance = %g; must be finite and >= 0 (0: never stop on EI)",
                       ei_tolerance));
  if (stall_iterations < 0)
    return fail(integer("stall_iterations", stall_iterations, "must be >= 0 (0: never)"));
  if (!(stall_tolerance > 0.0 && stall_tolerance < 1.0))
    return fail(Format("stall_tolerance = %g; must be in (0, 1)", stall_tolerance));
  if (!(std::isfinite(non_finite_margin) && non_finite_margin > 0.0))
    return fail(
        Format("non_finite_margin = %g; must be finite and > 0", non_finite_margin));
  if (hyperparameter_starts < 0)
    return fail(integer("hyperparameter_starts", hyperparameter_starts, "must be >= 0"));
  if (hyperparameter_searches < 1)
    return fail(
        integer("hyperparameter_searches", hyperparameter_searches, "must be >= 1"));
  if (!trust_region) return true;
  if (!(trust_region_initial_length > 0.0 && trust_region_initial_length <= 2.0))
    return fail(Format("trust_region_initial_length = %g; must be in (0, 2]",
                       trust_region_initial_length));
  if (!(trust_region_max_length >= trust_region_initial_length &&
        trust_region_max_length <= 2.0))
    return fail(Format("trust_region_max_length = %g; must be in "
                       "[trust_region_initial_length = %g, 2]",
                       trust_region_max_length, trust_region_initial_length));
  if (!(trust_region_min_length >= kMinTrustRegionLength &&
        trust_region_min_length <= trust_region_initial_length))
    return fail(Format("trust_region_min_length = %g; must be in "
                       "[1e-8, trust_region_initial_length = %g]",
                       trust_region_min_length, trust_region_initial_length));
  if (trust_region_success_tolerance < 1)
    return fail(integer("trust_region_success_tolerance", trust_region_success_tolerance,
                        "must be >= 1"));
  if (trust_region_failure_tolerance < 0)
    return fail(integer("trust_region_failure_tolerance", trust_region_failure_tolerance,
                        "must be >= 0 (0: max(4, dim))"));
  if (!(std::isfinite(trust_region_improvement) && trust_region_improvement >= 0.0))
    return fail(Format("trust_region_improvement = %g; must be finite and >= 0",
                       trust_region_improvement));
  if (!(std::isfinite(trust_region_fit_factor) && trust_region_fit_factor >= 1.0))
    return fail(Format("trust_region_fit_factor = %g; must be finite and >= 1",
                       trust_region_fit_factor));
  if (trust_region_max_points < 2)
    return fail(
        integer("trust_region_max_points", trust_region_max_points, "must be >= 2"));
  return true;
}

BayesianOptimization::Options BayesianOptimization::Options::Paper() {
  Options o;
  o.acquisition = Acquisition::kUpperConfidenceBound;
  o.kappa = 2.576;
  o.initial_points = 4;
  o.max_iterations = 45;
  o.ei_tolerance = 0.0;
  o.stall_iterations = 0;
  o.warp_outputs = false;
  o.trust_region = false;
  return o;
}

EstimateResult BayesianOptimization::DoEstimate(const EstimationProblem& problem,
                                                const EstimatorOptions& options) const {
  std::string why;
  if (!options_.IsValid(&why)) throw std::invalid_argument("bo: " + why);
  const Options& o = options_;
  const int d = static_cast<int>(problem.estimated.size());
  const RandomStream rng(options.seed, RandomStream::Purpose::kEstimator);
  Eigen::VectorXd lo(d), width(d);
  for (int k = 0; k < d; ++k) {
    lo(k) = problem.lower[problem.estimated[k]];
    width(k) = problem.upper[problem.estimated[k]] - lo(k);
  }
  auto estimated = [&](const Eigen::VectorXd& u) {  // unit box -> estimated parameters
    std::vector<double> v(d);
    for (int k = 0; k < d; ++k)
      v[k] = std::clamp(lo(k) + u(k) * width(k), lo(k), lo(k) + width(k));
    return v;
  };
  auto full = [&](const Eigen::VectorXd& u) {
    std::vector<double> p = problem.start;
    const std::vector<double> v = estimated(u);
    for (int k = 0; k < d; ++k) p[problem.estimated[k]] = v[k];
    return p;
  };

  EstimateResult result;
  EstimatorSummary& summary = result.summary;
  std::vector<Eigen::VectorXd> points;  // unit box
  std::vector<double> values, noise;    // -inf for a non-finite value; se^2
  auto evaluate = [&](const Eigen::VectorXd& u) {
    const ObjectiveValue v = problem.objective(full(u));
    ++summary.evaluations;
    const bool finite = std::isfinite(v.value);
    if (!finite) ++summary.non_finite_evaluations;
    const double se = std::isfinite(v.standard_error) ? std::abs(v.standard_error) : 0.0;
    return std::make_pair(finite ? v.value : -kInf, se * se);
  };
  auto observe = [&](const Eigen::VectorXd& u) {
    const auto [value, var] = evaluate(u);
    points.push_back(u);
    values.push_back(value);
    noise.push_back(var);
    return value;
  };

  // 1. The design: the start, then a Latin hypercube. One evaluation is kept for the
  // recommendation whenever the budget allows.
  const int budget = options.max_evaluations >= 2 ? options.max_evaluations - 1 : 1;
  const int design =
      std::min(o.initial_points > 0 ? o.initial_points : 2 * d + 2, budget);
  Eigen::VectorXd u_start(d);
  for (int k = 0; k < d; ++k)
    u_start(k) = (problem.start[problem.estimated[k]] - lo(k)) / width(k);
  summary.initial_value = observe(u_start);
  const Eigen::MatrixXd lhs =
      internal::LatinHypercube(rng, kDesignStream, 0, design - 1, d);
  for (int i = 0; i < lhs.rows(); ++i) observe(lhs.row(i).transpose());

  // 2. The loop: fit, recommend, check the stops, evaluate the next point.
  GaussianProcess::Options gp_options;
  gp_options.seed = options.seed;
  gp_options.starts = o.hyperparameter_starts;
  gp_options.local_searches = o.hyperparameter_searches;
  GaussianProcess gp(gp_options);
  std::optional<Eigen::VectorXd> recommendation;
  int still = 0;
  internal::TrustRegion region(o, d);
  bool exact = true;  // every standard error so far 0
  int incumbent = -1;  // the best observation (the first of equals)
  // The trust region's centre: the best observation, or with Monte Carlo noise the
  // evaluated point of best posterior mean in the last fit (a lucky draw of noise
  // would otherwise hold the box).
  int centre_index = -1;
  double centre_mean = -kInf;  // its posterior mean, units of y (noisy objectives)
  // The box's edges relative to region.length(), geometric mean 1: all 1, or the GP's
  // length scales (in the unit box's units) when trust_region_anisotropic.
  Eigen::VectorXd shape = Eigen::VectorXd::Ones(d);
  Eigen::VectorXd focus_lo, focus_width;  // the box last announced to problem.focus
  // The last fit's inputs: its box (z = (u - fit_lo) / fit_width) and the points it
  // saw, so that the result's fallback asks the GP in the coordinates it was fitted in.
  Eigen::VectorXd fit_lo, fit_width;
  std::vector<int> fit_used;
  for (int it = 0;; ++it) {
    const int n = static_cast<int>(points.size());
    double best = -kInf, worst = kInf;
    for (int i = 0; i < n; ++i) {
      const double v = values[i];
      if (!std::isfinite(v)) continue;
      if (v > best) best = v, incumbent = i;  // the first of equals: ties do not move it
      worst = std::min(worst, v);
      exact = exact && noise[i] == 0.0;
    }
    Eigen::VectorXd next(d);
    double log_max_ei = kInf;
    if (std::isfinite(best)) {
      const double range = best - worst;
      const double margin =
          o.non_finite_margin * (range > 0.0 ? range : std::max(1.0, std::abs(worst)));
      // The GP's inputs: the unit box, or with a trust region the box around the
      // incumbent mapped onto it (z = (u - box_lo) / box_width) and only the points
      // near it.
      Eigen::VectorXd box_lo = Eigen::VectorXd::Zero(d), box_width = Eigen::VectorXd::Ones(d);
      std::vector<int> used(n);
      std::iota(used.begin(), used.end(), 0);
      if (o.trust_region) {
        if (exact || centre_index < 0) centre_index = incumbent;
        const Eigen::VectorXd& centre = points[centre_index];
        for (int k = 0; k < d; ++k) {
          const double half = 0.5 * region.length() * shape(k);
          box_lo(k) = std::max(0.0, centre(k) - half);
          box_width(k) = std::min(1.0, centre(k) + half) - box_lo(k);
        }
        used = internal::NearbyPoints(points, centre, box_lo, box_width,
                                      o.trust_region_fit_factor, design,
                                      o.trust_region_max_points);
        const Eigen::VectorXd box_hi = box_lo + box_width;
        const bool inside =
            focus_width.size() == d &&
            (box_lo.array() >= focus_lo.array()).all() &&
            (box_hi.array() <= (focus_lo + focus_width).array()).all();
        const bool halved =
            inside && (box_width.array() * 2.0 * kFocusExpansion <= focus_width.array()).all();
        if (problem.focus && (!inside || halved)) {  // later evaluations lie in the box
          const Eigen::VectorXd mid = box_lo + 0.5 * box_width;
          Eigen::VectorXd f_lo = (mid - 0.5 * kFocusExpansion * box_width).cwiseMax(0.0);
          Eigen::VectorXd f_hi = (mid + 0.5 * kFocusExpansion * box_width).cwiseMin(1.0);
          if (!inside && focus_width.size() == d) {  // grow it: no rebuild for a move
            f_lo = f_lo.cwiseMin(focus_lo);
            f_hi = f_hi.cwiseMax(focus_lo + focus_width);
          }
          focus_lo = f_lo;
          focus_width = f_hi - f_lo;
          std::vector<double> flo = problem.start, fhi = problem.start;
          for (int k = 0; k < d; ++k) {
            const int i = problem.estimated[k];
            flo[i] = lo(k) + focus_lo(k) * width(k);
            fhi[i] = std::min(lo(k) + width(k), flo[i] + focus_width(k) * width(k));
          }
          problem.focus(flo, fhi);
        }
      }
      const int m = static_cast<int>(used.size());
      Eigen::MatrixXd x(m, d);
      Eigen::VectorXd y(m), noise_var(m);
      for (int r = 0; r < m; ++r) {
        const int i = used[r];
        x.row(r) = (points[i] - box_lo).cwiseQuotient(box_width).transpose();
        y(r) = std::isfinite(values[i]) ? values[i] : worst - margin;
        noise_var(r) = noise[i];
        if (o.warp_outputs) {  // y -> -log(1 + best - y), noise by the delta method
          const double gap = 1.0 + best - y(r);
          y(r) = -std::log(gap);
          noise_var(r) /= gap * gap;
        }
      }
      std::optional<Eigen::VectorXd> previous;  // in the GP's inputs
      if (recommendation) {
        previous = (*recommendation - box_lo).cwiseQuotient(box_width);
        if (previous->minCoeff() < 0.0 || previous->maxCoeff() > 1.0) previous.reset();
      }
      const std::optional<internal::Proposal> proposal =
          internal::ProposeNext(o, rng, static_cast<uint32_t>(it), x, y, noise_var,
                                previous ? &*previous : nullptr, &gp);
      if (!proposal) {
        summary.termination = TerminationType::kFailure;
        summary.message =
            "the Gaussian process could not be fitted (covariance not "
            "positive definite with jitter up to 1e-2)";
        break;
      }
      fit_lo = box_lo;
      fit_width = box_width;
      fit_used = used;
      if (o.trust_region && o.trust_region_anisotropic) {
        // TuRBO's box: edges in proportion to the length scales, which the GP gives
        // in units of this box's widths.
        const Eigen::VectorXd log_scale =
            gp.hyperparameters().log_length_scales + box_width.array().log().matrix();
        // At most exp(kLogMaxAspect) between edges: the length scales come back in the units
        // of the box they shaped, and uncapped that loop can run away.
        const double mid = 0.5 * (log_scale.maxCoeff() + log_scale.minCoeff());
        Eigen::VectorXd capped = log_scale.array().min(mid + 0.5 * kLogMaxAspect)
                                     .max(mid - 0.5 * kLogMaxAspect).matrix();
        shape = (capped.array() - capped.mean()).exp().matrix();
      }
      if (o.trust_region && !exact) {
        Eigen::VectorXd x_mean;
        gp.Predict(x, &x_mean, nullptr);
        Eigen::Index r_best = 0;
        const double m = x_mean.maxCoeff(&r_best);
        centre_index = used[r_best];
        centre_mean = o.warp_outputs ? best + 1.0 - std::exp(-m) : m;  // unwarped
      }
      const Eigen::VectorXd proposed =
          box_lo + proposal->recommendation.cwiseProduct(box_width);
      if (recommendation) {
        const double moved = (proposed - *recommendation).lpNorm<Eigen::Infinity>();
        still = moved < o.stall_tolerance ? still + 1 : 0;
      }
      // With a trust region and an exact objective the best observation is the
      // estimate (as in CEM): the GP's mean smooths the cliff it sits next to.
      recommendation = o.trust_region && exact ? points[incumbent] : proposed;
      next = (box_lo + proposal->next.cwiseProduct(box_width)).cwiseMax(0.0).cwiseMin(1.0);
      log_max_ei = proposal->log_max_ei;
      // The trace holds the best value observed (the GP's mean is in warped units).
      summary.trace.push_back({summary.evaluations, best, estimated(*recommendation)});
    } else {
      for (int k = 0; k < d; ++k)
        next(k) = rng.Uniforms(kFallbackStream, static_cast<uint32_t>(it),
                               static_cast<uint32_t>(k / 4))[k % 4];
      summary.trace.push_back({summary.evaluations, -kInf, estimated(u_start)});
    }
    if (options.progress) options.progress(it, summary.evaluations, best);

    if (o.trust_region && region.collapsed()) {
      summary.termination = TerminationType::kConverged;
      summary.message =
          "converged: the trust region collapsed, its edge " +
          Format("%.3g < trust_region_min_length = %g", region.length(),
                 o.trust_region_min_length) +
          " after " + std::to_string(region.halvings()) + " halvings and " +
          std::to_string(region.doublings()) + " doublings";
      break;
    }
    if (!o.trust_region && o.stall_iterations > 0 && still >= o.stall_iterations) {
      summary.termination = TerminationType::kNoImprovement;
      summary.message = "no improvement: the recommendation moved less than " +
                        Format("stall_tolerance = %g", o.stall_tolerance) +
                        " x box width for " + std::to_string(o.stall_iterations) +
                        " iterations";
      break;
    }
    if (!o.trust_region && o.ei_tolerance > 0.0 && log_max_ei < std::log(o.ei_tolerance)) {
      summary.termination = TerminationType::kConverged;
      summary.message = "converged: the largest expected improvement, " +
                        Format("%.3g x output std, is below ei_tolerance = %g",
                               std::exp(log_max_ei), o.ei_tolerance);
      break;
    }
    if (it >= o.max_iterations) {
      summary.termination = TerminationType::kMaxIterations;
      summary.message = "reached max_iterations = " + std::to_string(o.max_iterations);
      break;
    }
    // With a trust region and an exact objective the result needs no evaluation of
    // its own: the whole budget may be spent.
    const bool as_observed = o.trust_region && exact;
    if (summary.evaluations >= (as_observed ? options.max_evaluations : budget)) {
      summary.termination = TerminationType::kMaxEvaluations;
      summary.message =
          "reached max_evaluations = " + std::to_string(options.max_evaluations) +
          (!as_observed && options.max_evaluations >= 2
               ? " (the last one evaluates the recommendation)"
               : "");
      break;
    }
    const double value = observe(next);
    ++summary.iterations;
    if (o.trust_region && std::isfinite(best)) {
      // A success beats the best observation, or with noise the centre's mean.
      const double reference = exact ? best : centre_mean;
      region.Record(value > reference +
                                o.trust_region_improvement * std::max(1.0, std::abs(best)));
    }
  }

  // 3. The result: the recommendation, evaluated once more. Without a finite value
  // there is none; without budget (or if that evaluation is non-finite) it falls back
  // to the evaluated point with the best posterior mean.
  if (!recommendation) {
    if (summary.termination != TerminationType::kFailure) {
      summary.termination = TerminationType::kFailure;
      summary.message = "every evaluation was non-finite";
    }
    // A first fit that failed leaves no recommendation, but the design was evaluated:
    // its best point, not the start, is what this run found.
    int best_seen = -1;
    for (size_t i = 0; i < points.size(); ++i)
      if (std::isfinite(values[i]) && (best_seen < 0 || values[i] > values[best_seen]))
        best_seen = static_cast<int>(i);
    if (best_seen >= 0) {
      summary.message += "; the result is the best evaluated point";
      result.params = full(points[best_seen]);
      result.log_likelihood = values[best_seen];
      summary.final_value = values[best_seen];
      return result;
    }
    result.params = problem.start;
    result.log_likelihood = summary.initial_value;
    summary.final_value = result.log_likelihood;
    return result;
  }
  if (o.trust_region && exact && incumbent >= 0) {  // the best observation, as it is
    result.params = full(points[incumbent]);
    result.log_likelihood = values[incumbent];
    summary.final_value = values[incumbent];
    return result;
  }
  if (summary.evaluations < options.max_evaluations) {
    const auto [value, var] = evaluate(*recommendation);
    (void)var;
    if (std::isfinite(value)) {
      result.params = full(*recommendation);
      result.log_likelihood = value;
      summary.final_value = value;
      return result;
    }
    summary.message +=
        "; the recommendation's value was non-finite, so the result is "
        "the evaluated point with the best posterior mean";
  }
  // The GP's inputs are the last fit's box mapped onto the unit box (the whole box
  // without a trust region), so a point is predicted at its image there, and only the
  // points that fit saw are ranked: elsewhere its mean is the prior's, not a value.
  // Without a fitted GP (the last fit failed) the best observation is taken.
  int chosen = -1;
  double chosen_mean = -kInf;
  auto consider = [&](int i, double m) {
    if (!std::isfinite(values[i])) return;
    if (chosen < 0 || m > chosen_mean) chosen = i, chosen_mean = m;
  };
  if (gp.fitted())
    for (const int i : fit_used)
      consider(i, gp.PredictMean((points[i] - fit_lo).cwiseQuotient(fit_width)));
  if (chosen < 0)
    for (size_t i = 0; i < points.size(); ++i)
      consider(static_cast<int>(i), values[i]);
  result.params = full(points[chosen]);
  result.log_likelihood = values[chosen];
  summary.final_value = values[chosen];
  return result;
}

}  // namespace glimpse
