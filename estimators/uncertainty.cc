#include "estimators/uncertainty.h"

#include <Eigen/Dense>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "inference/profile_likelihood.h"
#include "inference/random_stream.h"
#include "inference/smoothed_likelihood.h"

namespace glimpse {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// The point on one side of x0 where f falls to `cut`, within [lo, hi]; the bound if f
// stays above it.
double Crossing(const std::function<double(double)>& f, double x0, double bound, double cut) {
  if (f(bound) >= cut) return bound;
  double inside = x0, outside = bound;
  for (int i = 0; i < 60 && std::abs(outside - inside) > 1e-12 * (1.0 + std::abs(x0)); ++i) {
    const double mid = 0.5 * (inside + outside);
    (f(mid) >= cut ? inside : outside) = mid;
  }
  return 0.5 * (inside + outside);
}

}  // namespace

bool UncertaintyOptions::IsValid(std::string* why) const {
  if (!(level > 0.0 && level < 1.0)) return *why = "level must be in (0, 1)", false;
  if (!(temperature > 0.0)) return *why = "temperature must be > 0", false;
  return true;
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

Uncertainty EstimateUncertainty(const TrajectoryLikelihood& engine,
                                const std::vector<double>& estimate,
                                const std::vector<int>& estimated,
                                const std::vector<double>& lower,
                                const std::vector<double>& upper,
                                const UncertaintyOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) throw std::invalid_argument("uncertainty: " + why);
  const double cut_drop = ProfileCut(options.level);
  const double best = engine.Evaluate(estimate).log_likelihood;
  Uncertainty u;
  std::vector<bool> threshold;
  for (int i : estimated) threshold.push_back(HasThreshold(engine, i, estimate));
  // Pass 1: each parameter with the others at the estimate.
  for (size_t a = 0; a < estimated.size(); ++a) {
    const int i = estimated[a];
    if (threshold[a]) {
      u.intervals.push_back(ExactProfile(engine, estimate, i, lower[i], upper[i]).Interval(cut_drop));
      continue;
    }
    auto f = [&](double v) {
      std::vector<double> p = estimate;
      p[i] = v;
      return engine.Evaluate(p).log_likelihood;
    };
    u.intervals.push_back({Crossing(f, estimate[i], lower[i], best - cut_drop),
                           Crossing(f, estimate[i], upper[i], best - cut_drop)});
  }
  // Pass 2, for pairs of threshold parameters (the cone's corner couples r_obs and
  // theta_obs): widen each interval by the exact profiles taken with the other held
  // at its interval's ends, against the same cut. This follows the ridge of the joint
  // region that holding the other at its estimate misses.
  std::vector<std::pair<double, double>> widened = u.intervals;
  for (size_t a = 0; a < estimated.size(); ++a) {
    if (!threshold[a]) continue;
    for (size_t b = 0; b < estimated.size(); ++b) {
      if (b == a || !threshold[b]) continue;
      for (double other : {u.intervals[b].first, u.intervals[b].second}) {
        std::vector<double> at = estimate;
        at[estimated[b]] = other;
        const ProfileCurve c = ExactProfile(engine, at, estimated[a], lower[estimated[a]],
                                            upper[estimated[a]]);
        for (size_t piece = 0; piece < c.values.size(); ++piece) {
          if (c.values[piece] < best - cut_drop) continue;  // the joint maximum's cut
          const auto [lo, hi] = c.Piece(piece);
          widened[a].first = std::min(widened[a].first, lo);
          widened[a].second = std::max(widened[a].second, hi);
        }
      }
    }
  }
  u.intervals = widened;
  u.method = "profile likelihood (exact for thresholds, cone pairs followed along their "
             "ridge), the other parameters at the estimate";

  const size_t k = estimated.size();
  u.correlation.assign(k, std::vector<double>(k, kNaN));
  u.standard_errors.assign(k, kNaN);
  u.sandwich_standard_errors.assign(k, kNaN);
  try {
    const SmoothedLikelihood smooth(engine);
    Eigen::MatrixXd H(k, k);
    for (size_t b = 0; b < k; ++b) {
      const int j = estimated[b];
      const double h = 1e-4 * (upper[j] - lower[j]);
      std::vector<double> plus = estimate, minus = estimate;
      plus[j] = std::min(estimate[j] + h, upper[j]);
      minus[j] = std::max(estimate[j] - h, lower[j]);
      const auto gp = smooth.Evaluate(plus, options.temperature).gradient;
      const auto gm = smooth.Evaluate(minus, options.temperature).gradient;
      for (size_t a = 0; a < k; ++a) H(a, b) = (gp[estimated[a]] - gm[estimated[a]]) / (plus[j] - minus[j]);
    }
    H = 0.5 * (H + H.transpose()).eval();
    const Eigen::MatrixXd cov = (-H).inverse();
    for (size_t a = 0; a < k; ++a)
      for (size_t b = 0; b < k; ++b)
        u.correlation[a][b] = cov(a, b) / std::sqrt(cov(a, a) * cov(b, b));
    // Sandwich: H^-1 B H^-1, B the outer products of the per-trajectory scores.
    const SmoothedValue at = smooth.Evaluate(estimate, options.temperature, true);
    Eigen::MatrixXd B = Eigen::MatrixXd::Zero(k, k);
    for (const std::vector<double>& g : at.per_trajectory) {
      Eigen::VectorXd sc(k);
      for (size_t a = 0; a < k; ++a) sc(a) = g[estimated[a]];
      B += sc * sc.transpose();
    }
    const Eigen::MatrixXd sandwich = cov * B * cov;
    for (size_t a = 0; a < k; ++a) {
      u.standard_errors[a] = std::sqrt(cov(a, a));
      u.sandwich_standard_errors[a] = std::sqrt(sandwich(a, a));
    }
    u.method += "; correlation from the smoothed Hessian at temperature " +
                std::to_string(options.temperature);
  } catch (const std::invalid_argument&) {
    u.method += "; no correlation (the observation space has no smooth form)";
  }
  return u;
}

}  // namespace glimpse
