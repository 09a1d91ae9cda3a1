#include "estimators/full_profile.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include "estimators/level_crossing.h"
#include "estimators/profile_estimator.h"

namespace glimpse {
namespace {

// Brackets of the other parameters, in scales (their conditional widths): a smooth one
// searches +/- kBracketScales to kLineSearchScale of a scale (a p_obs off by 1e-3 of
// its interval costs ~1e-6 nats); a threshold one sweeps +/- kThresholdBracketScales,
// since along a ridge it moves by about as much as the profiled parameter.
constexpr double kBracketScales = 2.0;
constexpr double kThresholdBracketScales = 8.0;
constexpr double kLineSearchScale = 1e-3;
// A smooth maximiser this close to its bracket's edge (fraction of the bracket) may
// lie beyond it: the search is repeated on a bracket twice as wide.
constexpr double kEdgeFraction = 0.01;
constexpr int kMaxWidenings = 8;
// Searches end at this fraction of the box, whatever the interval.
constexpr double kMinimumResolution = 1e-9;
constexpr int kMaxExpansions = 60;
// A smooth parameter's first step out of its conditional interval, as a fraction of
// that interval's half-width.
constexpr double kSmoothFirstStep = 0.25;
constexpr int kMaxBisections = 40;

}  // namespace

FullProfile::FullProfile(const TrajectoryLikelihood& engine, std::vector<double> estimate,
                         std::vector<int> estimated, std::vector<double> lower,
                         std::vector<double> upper, int index, std::vector<double> scales)
    : engine_(engine),
      estimated_(std::move(estimated)),
      lower_(std::move(lower)),
      upper_(std::move(upper)),
      scales_(std::move(scales)),
      index_(index),
      center_(estimate.at(index)),
      threshold_(HasThreshold(engine, index, estimate)),
      best_point_(estimate),
      best_value_(engine.Evaluate(estimate).log_likelihood) {
  if (std::find(estimated_.begin(), estimated_.end(), index_) == estimated_.end())
    throw std::invalid_argument("full profile: parameter " + std::to_string(index_) +
                                " is not among the estimated ones");
  if (scales_.empty())
    for (size_t i = 0; i < lower_.size(); ++i) scales_.push_back(upper_[i] - lower_[i]);
  if (scales_.size() != lower_.size())
    throw std::invalid_argument("full profile: scales need one entry per parameter");
  evaluations_ = 1;
  maximisers_.emplace(center_, std::move(estimate));
}

const std::vector<double>& FullProfile::NearestMaximiser(double v) const {
  auto above = maximisers_.lower_bound(v);
  if (above == maximisers_.end()) return std::prev(above)->second;
  if (above == maximisers_.begin()) return above->second;
  auto below = std::prev(above);
  return v - below->first <= above->first - v ? below->second : above->second;
}

double FullProfile::operator()(double v) {
  v = std::clamp(v, lower_[index_], upper_[index_]);
  std::vector<double> point = NearestMaximiser(v);
  point[index_] = v;
  std::vector<int> others;
  std::vector<bool> threshold(point.size(), false);
  for (int i : estimated_) {
    if (i == index_) continue;
    others.push_back(i);
    threshold[i] = HasThreshold(engine_, i, point);
  }
  double value = 0.0;
  if (others.empty()) {
    value = engine_.Evaluate(point).log_likelihood;
    ++evaluations_;
  } else {
    // Every other parameter searches around its last maximiser. A threshold one
    // sweeps kThresholdBracketScales scales, widened while its best piece is cut
    // (ExactProfileAround: a sweep over the whole box costs one update per crossing
    // in it); a smooth one line-searches a bracket of kBracketScales scales, widened
    // while its maximiser sits near an edge that is not the box's.
    std::vector<double> half(point.size(), 0.0), lo = lower_, hi = upper_;
    ProfileEstimator::Options inner;
    inner.line_search_tolerance = kLineSearchScale / (2.0 * kBracketScales);
    // The diagonal probes cost 16 evaluations a point and changed no interval of the
    // 50-dataset coverage study (test/estimators/uncertainty_test.cc): off.
    inner.diagonal_probes = false;
    std::vector<int> smooth;
    for (int j : others) {
      const double box = upper_[j] - lower_[j];
      if (threshold[j]) {
        half[j] = kThresholdBracketScales * scales_[j];
        inner.threshold_window = std::min(inner.threshold_window, half[j] / box);
      } else {
        half[j] = kBracketScales * scales_[j];
        smooth.push_back(j);
      }
    }
    if (others.size() == 1 && threshold[others[0]]) {
      // One threshold parameter left: its exact profile is the exact maximum over it.
      const int j = others[0];
      const ProfileCurve c =
          ExactProfileAround(engine_, point, j, lower_[j], upper_[j], half[j], &evaluations_);
      value = c.values[c.ArgMax()];
      point[j] = c.Best();
    } else {
      for (int widening = 0;; ++widening) {
        for (int j : smooth) {
          lo[j] = std::max(lower_[j], point[j] - half[j]);
          hi[j] = std::min(upper_[j], point[j] + half[j]);
        }
        const EstimateResult fit = ProfileEstimator(inner).Estimate(
            LikelihoodProblem(engine_, others, lo, hi, point), {});
        evaluations_ += fit.summary.evaluations;
        value = fit.log_likelihood;
        point = fit.params;
        bool at_edge = false;
        for (int j : smooth) {
          const double margin = kEdgeFraction * (hi[j] - lo[j]);
          const bool low = point[j] - lo[j] < margin && lo[j] > lower_[j];
          const bool high = hi[j] - point[j] < margin && hi[j] < upper_[j];
          if (low || high) at_edge = true, half[j] *= 2.0;
        }
        if (!at_edge || widening == kMaxWidenings) break;
      }
    }
  }
  if (value > best_value_) best_value_ = value, best_point_ = point;
  maximisers_[v] = std::move(point);
  return value;
}

ProfileCurve FullProfile::ConditionalThrough(double v) {
  ++evaluations_;  // an exact sweep costs about one evaluation
  std::vector<double> through = NearestMaximiser(v);
  ProfileCurve c = ExactProfile(engine_, through, index_, lower_[index_], upper_[index_]);
  // The curve covers the whole bounds: a piece above every point seen so far is a more
  // likely point, which the fit must hear of (with one parameter, nothing else looks
  // there, and an estimator stopped short was reported as it stood).
  if (c.values[c.ArgMax()] > best_value_) {
    through[index_] = c.Best();
    best_value_ = c.values[c.ArgMax()];
    best_point_ = std::move(through);
  }
  return c;
}

std::pair<double, double> FullProfileInterval(FullProfile& profile,
                                              std::pair<double, double> conditional,
                                              double cut, double relative_tolerance) {
  const double center = profile.center();
  const double lo = profile.lower(), hi = profile.upper(), width = hi - lo;
  const double resolution = std::max(relative_tolerance * (conditional.second - conditional.first),
                                     kMinimumResolution * width);
  double ends[2];
  for (int side : {-1, 1}) {
    const double bound = side < 0 ? lo : hi;
    // The conditional interval is inside the full one: step out from its end (a piece
    // boundary of a threshold belongs to the next piece, so it is not evaluated).
    double inside = side < 0 ? conditional.first : conditional.second;
    double inside_value = std::numeric_limits<double>::quiet_NaN();
    double step = std::max(std::abs(inside - center), resolution);
    if (!profile.is_threshold()) {
      // A smooth profile leaves its conditional interval slowly (the others absorb
      // little), and its value at the end starts the regula falsi below.
      inside_value = profile(inside);
      step = std::max(kSmoothFirstStep * std::abs(inside - center), resolution);
    }
    double outside = std::numeric_limits<double>::quiet_NaN(), outside_value = 0.0;
    // A threshold's conditional end is a piece boundary, where its step function
    // drops: the first look is just across it, and if the profile is below the cut
    // there as well, the boundary is the end (to the resolution).
    bool across_boundary = profile.is_threshold();
    for (int k = 0; k < kMaxExpansions && inside != bound && !(inside_value < cut); ++k) {
      const double v = std::clamp(inside + side * (across_boundary ? resolution : step), lo, hi);
      const double value = profile(v);
      if (value < cut) {
        if (!across_boundary) outside = v, outside_value = value;
        break;
      }
      inside = v, inside_value = value;
      if (!across_boundary) step *= 2.0;
      across_boundary = false;
    }
    if (!std::isnan(outside)) {
      if (profile.is_threshold()) {
        // A step function: bisection.
        for (int k = 0; k < kMaxBisections && std::abs(outside - inside) > resolution; ++k) {
          const double mid = 0.5 * (inside + outside);
          (profile(mid) >= cut ? inside : outside) = mid;
        }
      } else {
        inside = LevelCrossing([&](double v) { return profile(v); }, cut, inside, inside_value,
                               outside, outside_value, resolution);
      }
    }
    double end = inside;
    if (profile.is_threshold()) {
      // The exact conditional profile through the last maximiser inside: every piece
      // above the cut is inside the full interval too.
      const ProfileCurve c = profile.ConditionalThrough(inside);
      for (size_t piece = 0; piece < c.values.size(); ++piece) {
        if (c.values[piece] < cut) continue;
        const auto [a, b] = c.Piece(piece);
        end = side < 0 ? std::min(end, a) : std::max(end, b);
      }
    }
    ends[side < 0 ? 0 : 1] = end;
  }
  return {std::min(ends[0], conditional.first), std::max(ends[1], conditional.second)};
}

}  // namespace glimpse
