#include "estimators/uncertainty.h"

#include <Eigen/Dense>
#include <cmath>
#include <cstdio>
#include <limits>
#include <stdexcept>

#include "estimators/full_profile.h"
#include "estimators/level_crossing.h"
#include "estimators/local_curvature.h"
#include "estimators/profile_estimator.h"
#include "inference/profile_likelihood.h"
#include "inference/random_stream.h"

namespace glimpse {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
// Conditional intervals of smooth parameters end within this fraction of the distance
// from the estimate to the bound.
constexpr double kCrossingResolution = 1e-7;
// The smallest line-search scale of the full profiles, as a fraction of the box.
constexpr double kMinimumScale = 1e-6;
// The Hessian's steps, as fractions of each interval (of its half-width: about one
// standard error) and of the room to the box's nearer bound.
constexpr double kCurvatureStep = 0.5;
constexpr double kInsideBox = 0.999;

// The point on one side of x0 where f falls to `cut`, within [x0, bound]; the bound if
// f stays above it. f is the hard likelihood along a smooth parameter.
double Crossing(const std::function<double(double)>& f, double x0, double bound, double cut) {
  const double f_bound = f(bound);
  if (f_bound >= cut) return bound;
  return LevelCrossing(f, cut, x0, f(x0), bound, f_bound,
                       kCrossingResolution * std::abs(bound - x0));
}

}  // namespace

bool UncertaintyOptions::IsValid(std::string* why) const {
  if (!(level > 0.0 && level < 1.0)) return *why = "level must be in (0, 1)", false;
  if (!(improvement_tolerance >= 0.0)) return *why = "improvement_tolerance must be >= 0", false;
  if (max_restarts < 0) return *why = "max_restarts must be >= 0", false;
  return true;
}

double ThresholdProfileCut(double level) {
  // P(max(E1, E2) <= c) = (1 - exp(-c))^2 for E1, E2 independent Exp(1).
  return -std::log1p(-std::sqrt(level));
}

double ProfileCut(double level) {
  // z with erf(z / sqrt 2) = level, by bisection; the chi-square(1) quantile is z^2.
  double lo = 0.0, hi = 40.0;
  for (int i = 0; i < 200; ++i) {
    const double mid = 0.5 * (lo + hi);
    (std::erf(mid / std::sqrt(2.0)) < level ? lo : hi) = mid;
  }
  const double z = 0.5 * (lo + hi);
  return 0.5 * z * z;
}

namespace {

// Each parameter's interval with the others at the estimate, cut at its level in
// `cuts` (log-likelihoods). With `follow_ridge`,
// pairs of threshold parameters (the cone's corner couples r_obs and theta_obs) are
// widened by the exact profiles taken with the other held at its interval's ends,
// against the same cut: that follows the ridge of the joint region which holding the
// other fixed misses.
std::vector<std::pair<double, double>> ConditionalIntervals(
    const TrajectoryLikelihood& engine, const std::vector<double>& estimate,
    const std::vector<int>& estimated, const std::vector<bool>& threshold,
    const std::vector<double>& lower, const std::vector<double>& upper,
    const std::vector<double>& cuts, bool follow_ridge) {
  std::vector<std::pair<double, double>> intervals;
  for (size_t a = 0; a < estimated.size(); ++a) {
    const int i = estimated[a];
    const double cut = cuts[a];
    if (threshold[a]) {
      const ProfileCurve c = ExactProfile(engine, estimate, i, lower[i], upper[i]);
      intervals.push_back(c.Interval(c.values[c.ArgMax()] - cut));
      continue;
    }
    auto f = [&](double v) {
      std::vector<double> p = estimate;
      p[i] = v;
      return engine.Evaluate(p).log_likelihood;
    };
    intervals.push_back(
        {Crossing(f, estimate[i], lower[i], cut), Crossing(f, estimate[i], upper[i], cut)});
  }
  std::vector<std::pair<double, double>> widened = intervals;
  for (size_t a = 0; a < estimated.size() && follow_ridge; ++a) {
    if (!threshold[a]) continue;
    for (size_t b = 0; b < estimated.size(); ++b) {
      if (b == a || !threshold[b]) continue;
      for (double other : {intervals[b].first, intervals[b].second}) {
        std::vector<double> at = estimate;
        at[estimated[b]] = other;
        const ProfileCurve c = ExactProfile(engine, at, estimated[a], lower[estimated[a]],
                                            upper[estimated[a]]);
        for (size_t piece = 0; piece < c.values.size(); ++piece) {
          if (c.values[piece] < cuts[a]) continue;
          const auto [lo, hi] = c.Piece(piece);
          widened[a].first = std::min(widened[a].first, lo);
          widened[a].second = std::max(widened[a].second, hi);
        }
      }
    }
  }
  return widened;
}

}  // namespace

Uncertainty EstimateUncertainty(const TrajectoryLikelihood& engine,
                                const std::vector<double>& given_estimate,
                                const std::vector<int>& estimated,
                                const std::vector<double>& lower,
                                const std::vector<double>& upper,
                                const UncertaintyOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) throw std::invalid_argument("uncertainty: " + why);
  Uncertainty u;
  std::vector<double> estimate = given_estimate;
  // Each parameter's drop from the maximum: the chi-square one where the likelihood is
  // smooth in it, the change-point one where it is a staircase (see the header): a
  // parameter declared a threshold, or one the space gives membership thresholds for
  // (`exact`: its conditional interval then comes from the exact profile).
  const auto& specs = engine.model().observation->parameters();
  const auto add = [](std::string& list, const std::string& name) {
    list += (list.empty() ? "" : ", ") + name;
  };
  std::vector<bool> exact, staircase;
  std::vector<double> drops;
  for (const int i : estimated) {
    exact.push_back(HasThreshold(engine, i, estimate));
    staircase.push_back(exact.back() || specs[i].kind == ParameterKind::kThreshold);
    drops.push_back(staircase.back() && !options.wilks_for_thresholds
                        ? ThresholdProfileCut(options.level)
                        : ProfileCut(options.level));
  }
  const double given_value = engine.Evaluate(estimate).log_likelihood;
  double best = given_value;
  const auto cuts = [&] {
    std::vector<double> c;
    for (const double d : drops) c.push_back(best - d);
    return c;
  };
  bool restarts_exhausted = false;
  for (int restart = 0;; ++restart) {
    // The full profiles follow the ridges themselves: no widening needed for them.
    u.intervals = ConditionalIntervals(engine, estimate, estimated, exact, lower, upper,
                                       cuts(), !options.full_profile);
    if (!options.full_profile) break;
    // The full profiles; a higher point met on the way means the estimate was not the
    // maximum: the intervals start again from there, against its cut.
    std::vector<double> better = estimate;
    double better_value = best;
    // The conditional widths size the line searches inside the profiles.
    std::vector<double> scales(lower.size(), 0.0);
    for (size_t a = 0; a < estimated.size(); ++a) {
      const int i = estimated[a];
      scales[i] = std::max(u.intervals[a].second - u.intervals[a].first,
                           kMinimumScale * (upper[i] - lower[i]));
    }
    for (size_t a = 0; a < estimated.size(); ++a) {
      FullProfile profile(engine, estimate, estimated, lower, upper, estimated[a], scales);
      u.intervals[a] = FullProfileInterval(profile, u.intervals[a], best - drops[a]);
      u.profile_evaluations += profile.evaluations();
      if (profile.best_value() > better_value)
        better_value = profile.best_value(), better = profile.best_point();
    }
    if (better_value <= best + options.improvement_tolerance) break;
    // The profiles' point is a maximum along their parameter only: the exact sweeps
    // (with their diagonal probes) take it on to a maximum of all of them.
    const EstimateResult polished =
        ProfileEstimator().Estimate(LikelihoodProblem(engine, estimated, lower, upper, better), {});
    if (polished.log_likelihood > better_value)
      better = polished.params, better_value = polished.log_likelihood;
    estimate = better;
    best = better_value;
    if (restart == options.max_restarts) {
      // No restart left: the higher point is still the estimate (a lower one is never
      // reported), but its intervals are those cut from the earlier, lower value:
      // wider than its own, so conservative.
      restarts_exhausted = true;
      break;
    }
  }
  if (best > given_value) {
    u.improved_estimate = estimate;
    u.improvement = best - given_value;
  }
  u.method = options.full_profile
                 ? "full profile likelihood (the other parameters re-optimised by exact "
                   "sweeps at each point)"
                 : "conditional profile likelihood (exact for thresholds, cone pairs followed "
                   "along their ridge), the other parameters at the estimate";
  {
    // Which cut each parameter had.
    std::string at_threshold, at_wilks;
    for (size_t a = 0; a < estimated.size(); ++a)
      add(staircase[a] && !options.wilks_for_thresholds ? at_threshold : at_wilks,
          specs[estimated[a]].name);
    char text[160];
    if (!at_threshold.empty()) {
      std::snprintf(text, sizeof text, "; cut %.3g nats below the maximum for ",
                    ThresholdProfileCut(options.level));
      u.method += text + at_threshold + " (thresholds: change-point limit)";
    }
    if (!at_wilks.empty()) {
      std::snprintf(text, sizeof text, "; cut %.3g nats for ", ProfileCut(options.level));
      u.method += text + at_wilks + " (Wilks)";
    }
  }
  if (restarts_exhausted)
    u.method += "; the last profiles met a higher point, reported as the estimate, after "
                "max_restarts = " + std::to_string(options.max_restarts) +
                " restarts: the intervals are cut from the lower value before it";

  const size_t all = estimated.size();
  u.correlation.assign(all, std::vector<double>(all, kNaN));
  u.standard_errors.assign(all, kNaN);
  u.sandwich_standard_errors.assign(all, kNaN);
  // The Hessian is taken over the smooth parameters only. A threshold parameter has
  // none: the likelihood is a staircase along it, and its estimate converges at rate n,
  // not sqrt(n), so holding it at the estimate changes nothing in the others'
  // asymptotic covariance. A parameter estimated on a bound of its box (p_obs = 1 from
  // data without a missed detection) is not at a maximum there: the likelihood still
  // rises through the bound, so it is left out too; its profile interval is what it has.
  std::vector<size_t> free;  // indices into `estimated`
  std::string stairs, on_bound;
  for (size_t a = 0; a < all; ++a) {
    const int j = estimated[a];
    if (staircase[a])
      add(stairs, specs[j].name);
    else if (estimate[j] <= lower[j] || estimate[j] >= upper[j])
      add(on_bound, specs[j].name);
    else
      free.push_back(a);
  }
  std::string without;
  if (!stairs.empty()) without += "; none for " + stairs + " (a staircase: see their intervals)";
  if (!on_bound.empty()) without += "; none for " + on_bound + " (estimated on a bound of its box)";
  const size_t k = free.size();
  std::vector<int> coordinates;
  std::vector<double> steps;
  for (const size_t a : free) {
    const int j = estimated[a];
    const double half = 0.5 * (u.intervals[a].second - u.intervals[a].first);
    const double room = std::min(estimate[j] - lower[j], upper[j] - estimate[j]);
    coordinates.push_back(j);
    steps.push_back(std::min(kCurvatureStep * half, kInsideBox * room));
  }
  bool usable = k > 0;
  for (const double h : steps) usable = usable && h > 0.0;
  if (!usable) {
    u.method += "; no standard errors" + without;
    return u;
  }
  const LocalCurvature curvature = CurvatureByDifferences(
      [&engine](const std::vector<double>& p) { return engine.Evaluate(p).per_trajectory; },
      estimate, coordinates, steps);
  u.curvature_evaluations = curvature.evaluations;
  const Eigen::MatrixXd minus_h = -curvature.hessian;
  if (Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(minus_h).eigenvalues().minCoeff() <= 0.0) {
    u.method += "; no standard errors: the likelihood is not concave at the estimate" + without;
    return u;
  }
  const Eigen::MatrixXd cov = minus_h.inverse();
  // Sandwich: H^-1 B H^-1, B the spread of the per-trajectory scores.
  const Eigen::MatrixXd sandwich = cov * curvature.score_outer * cov;
  for (size_t a = 0; a < k; ++a) {
    u.standard_errors[free[a]] = std::sqrt(cov(a, a));
    u.sandwich_standard_errors[free[a]] = std::sqrt(sandwich(a, a));
    for (size_t b = 0; b < k; ++b)
      u.correlation[free[a]][free[b]] = cov(a, b) / std::sqrt(cov(a, a) * cov(b, b));
  }
  u.method += "; standard errors and correlation from the Hessian of the likelihood (central "
              "differences at steps of a quarter of each interval)" + without;
  return u;
}

}  // namespace glimpse
