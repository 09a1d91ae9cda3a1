// Intervals and correlation of estimators/uncertainty.h: the cut against the
// chi-square quantile, and coverage over seeded datasets of a small scenario, fitted
// from the middle of the bounds.
#include "estimators/uncertainty.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <iostream>
#include <memory>
#include <random>

#include "estimators/observation_fit.h"
#include "inference/profile_likelihood.h"
#include "models/agent_model.h"
#include "models/cone_observation_space.h"
#include "test/inference/small_paper_dataset.h"

namespace glimpse {
namespace {

constexpr int kDatasets = 50;
constexpr double kRequiredCoverage = 0.90;
// Two evaluations of one log-likelihood on engines with different boxes (nats).
constexpr double kSameValueTolerance = 1e-6;

// Four trajectories of a (45, 0.5, p_obs) cone.
std::shared_ptr<const Dataset> SmallData(double p_obs, uint64_t seed) {
  return testing::SmallPaperDataset({.r_obs = 45.0, .theta_obs = 0.5, .p_obs = p_obs,
                                     .trajectories = 4, .max_steps = 1500, .seed = seed});
}

LikelihoodOptions OneThread() {
  LikelihoodOptions likelihood;
  likelihood.threads = 1;
  return likelihood;
}

// The exact profile estimator's maximum of `parameters` over [lower, upper] (the
// others at the data's truth), without intervals.
std::vector<double> ProfileMaximum(std::shared_ptr<const Dataset> data,
                                   const std::vector<std::string>& parameters,
                                   const std::vector<double>& lower,
                                   const std::vector<double>& upper) {
  const AgentModel model = PaperAgentModel();
  FitOptions options;
  options.estimator = "profile";
  options.parameters = parameters;
  for (const std::string& name : parameters) {
    const int i = FindParameter(model.observation->parameters(), name);
    options.bounds[name] = {lower[i], upper[i]};
  }
  options.likelihood = OneThread();
  options.uncertainty = false;
  return FitObservationModel(data, model, options).estimate.params;
}

TEST(ProfileCutTest, MatchesChiSquareQuantiles) {
  EXPECT_NEAR(ProfileCut(0.95), 3.841458820694124 / 2.0, 1e-9);
  EXPECT_NEAR(ProfileCut(0.99), 6.634896601021214 / 2.0, 1e-9);
}

// The threshold cut: by hand, and the quantile of max(E1, E2) by brute force.
TEST(ProfileCutTest, TheThresholdCutIsTheChangePointQuantile) {
  EXPECT_NEAR(ThresholdProfileCut(0.95), 3.6761383470778695, 1e-12);
  EXPECT_NEAR(ThresholdProfileCut(0.99), 5.2958079391204285, 1e-12);
  std::mt19937_64 random(1);
  std::exponential_distribution<double> e(1.0);
  constexpr int kDraws = 1000000;
  int below = 0;
  for (int i = 0; i < kDraws; ++i) below += std::max(e(random), e(random)) <= ThresholdProfileCut(0.95);
  // Binomial standard error 0.00022.
  EXPECT_NEAR(static_cast<double>(below) / kDraws, 0.95, 0.001);
}

TEST(UncertaintyTest, RejectsBadOptions) {
  UncertaintyOptions o;
  o.level = 1.5;
  std::string why;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_THAT(why, ::testing::HasSubstr("level"));
}

// At p_obs = 1 (data in which nothing inside the cone was missed) p_obs is estimated
// on its bound, where the likelihood still rises: it gets no Hessian standard error,
// nor do the cone's thresholds; the method names both reasons (before, p_obs's
// gradient through the bound made every standard error NaN without a word).
TEST(UncertaintyTest, AParameterOnItsBoundIsLeftOutOfTheHessian) {
  const auto data = SmallData(1.0, 2);
  const std::vector<double> lower = {20.0, 0.25, 0.3}, upper = {90.0, 1.0, 1.0};
  const TrajectoryLikelihood engine(data, PaperAgentModel(), lower, upper, OneThread());
  const std::vector<double> estimate =
      ProfileMaximum(data, {"r_obs", "theta_obs", "p_obs"}, lower, upper);
  ASSERT_EQ(estimate[2], 1.0);
  const Uncertainty joint = EstimateUncertainty(engine, estimate, {0, 1, 2}, lower, upper, {});
  EXPECT_THAT(joint.method, ::testing::HasSubstr("none for p_obs (estimated on a bound"));
  EXPECT_THAT(joint.method, ::testing::HasSubstr("none for r_obs, theta_obs (a staircase"));
  for (int k = 0; k < 3; ++k) {
    EXPECT_TRUE(std::isnan(joint.standard_errors[k])) << k;
    EXPECT_TRUE(std::isnan(joint.correlation[k][k])) << k;
  }
  EXPECT_EQ(joint.curvature_evaluations, 0);
}

// A threshold's interval is cut at the change-point limit, 3.68 nats below the
// maximum: by brute force over a grid of r_obs (theta_obs, p_obs fixed), every point
// outside the interval is below that cut and the pieces just inside its ends are at or
// above it; it contains the interval cut at Wilks's 1.92 nats, and is wider.
TEST(UncertaintyTest, AThresholdIntervalEndsWhereTheLikelihoodFallsByTheChangePointCut) {
  const std::vector<double> lower = {40.0, 0.5, 0.6}, upper = {50.0, 0.5, 0.6};
  const TrajectoryLikelihood engine(SmallData(0.6, 3), PaperAgentModel(), lower, upper,
                                    OneThread());
  std::vector<double> estimate = {45.0, 0.5, 0.6};
  const ProfileCurve curve = ExactProfile(engine, estimate, 0, lower[0], upper[0]);
  const auto [piece_lo, piece_hi] = curve.Piece(curve.ArgMax());
  estimate[0] = 0.5 * (piece_lo + piece_hi);
  const double best = engine.Evaluate(estimate).log_likelihood;
  const Uncertainty u = EstimateUncertainty(engine, estimate, {0}, lower, upper, {});
  UncertaintyOptions wilks;
  wilks.wilks_for_thresholds = true;
  const Uncertainty w = EstimateUncertainty(engine, estimate, {0}, lower, upper, wilks);
  ASSERT_TRUE(u.improved_estimate.empty());
  const auto [lo, hi] = u.intervals[0];
  const double cut = best - ThresholdProfileCut(0.95);
  const auto at = [&](double r) { return engine.Evaluate(std::vector<double>{r, 0.5, 0.6}).log_likelihood; };
  ASSERT_GT(lo, lower[0]);
  ASSERT_LT(hi, upper[0]);
  const double inside = 1e-7 * (hi - lo);
  EXPECT_GE(at(lo + inside), cut);
  EXPECT_GE(at(hi - inside), cut);
  constexpr int kGrid = 4000;
  for (int g = 0; g <= kGrid; ++g) {
    const double r = lower[0] + (upper[0] - lower[0]) * g / kGrid;
    if (r < lo || r > hi) {
      EXPECT_LT(at(r), cut) << "r_obs = " << r;
    }
  }
  EXPECT_LE(lo, w.intervals[0].first);
  EXPECT_GE(hi, w.intervals[0].second);
  EXPECT_GT(hi - lo, w.intervals[0].second - w.intervals[0].first);
  EXPECT_THAT(u.method, ::testing::HasSubstr("cut 3.68 nats below the maximum for r_obs"));
  EXPECT_THAT(w.method, ::testing::HasSubstr("cut 1.92 nats for r_obs (Wilks)"));
}

// The smooth p_obs: its standard error is 1 / sqrt(-f'') and its sandwich form
// sqrt(B) / -f'', with f'' and the per-trajectory scores of B by brute force (central
// differences at a step a hundredth of the interval's); neither depends on the box of
// the engine (the uncertainty windows of observation_fit.cc are such boxes).
// One threshold parameter, given a point on a lower piece than the maximum (an
// estimator stopped short): the intervals' exact curve covers the whole bounds, so the
// maximum's piece is seen, and it is reported as the better estimate. Only the
// multi-parameter profiles used to report one: this estimate was left as it stood.
TEST(UncertaintyTest, OneThresholdParameterStoppedShortIsMovedToTheMaximum) {
  const std::vector<double> lower = {40.0, 0.5, 0.6}, upper = {50.0, 0.5, 0.6};
  const TrajectoryLikelihood engine(SmallData(0.6, 3), PaperAgentModel(), lower, upper,
                                    OneThread());
  const std::vector<double> middle = {45.0, 0.5, 0.6};
  const ProfileCurve curve = ExactProfile(engine, middle, 0, lower[0], upper[0]);
  const size_t top = curve.ArgMax();
  // The lowest piece whose value is finite, far below the maximum.
  size_t low = top;
  for (size_t k = 0; k < curve.values.size(); ++k)
    if (std::isfinite(curve.values[k]) && curve.values[k] < curve.values[low]) low = k;
  ASSERT_LT(curve.values[low], curve.values[top] - 10.0);
  const auto [a, b] = curve.Piece(low);
  const Uncertainty u = EstimateUncertainty(engine, {0.5 * (a + b), 0.5, 0.6}, {0}, lower,
                                            upper, {});
  ASSERT_FALSE(u.improved_estimate.empty());
  const auto [top_lo, top_hi] = curve.Piece(top);
  EXPECT_GE(u.improved_estimate[0], top_lo);
  EXPECT_LE(u.improved_estimate[0], top_hi);
  EXPECT_NEAR(u.improvement, curve.values[top] - curve.values[low], 1e-6);
}

TEST(UncertaintyTest, TheStandardErrorOfASmoothParameterIsItsCurvaturesAndNotTheBoxs) {
  const auto data = SmallData(0.6, 4);
  const std::vector<double> lower = {45.0, 0.5, 0.05}, upper = {45.0, 0.5, 1.0};
  const TrajectoryLikelihood engine(data, PaperAgentModel(), lower, upper, OneThread());
  const std::vector<double> estimate = ProfileMaximum(data, {"p_obs"}, lower, upper);
  const Uncertainty u = EstimateUncertainty(engine, estimate, {2}, lower, upper, {});
  ASSERT_TRUE(u.improved_estimate.empty());
  const double h = 0.01 * (u.intervals[0].second - u.intervals[0].first);
  const auto at = [&](double p) {
    return engine.Evaluate(std::vector<double>{45.0, 0.5, p});
  };
  const LikelihoodResult plus = at(estimate[2] + h), minus = at(estimate[2] - h),
                         centre = at(estimate[2]);
  const double curvature =
      (plus.log_likelihood - 2.0 * centre.log_likelihood + minus.log_likelihood) / (h * h);
  std::vector<double> scores;
  double mean = 0.0;
  for (size_t t = 0; t < plus.per_trajectory.size(); ++t) {
    scores.push_back((plus.per_trajectory[t] - minus.per_trajectory[t]) / (2.0 * h));
    mean += scores.back() / static_cast<double>(plus.per_trajectory.size());
  }
  double spread = 0.0;
  for (const double s : scores) spread += (s - mean) * (s - mean);
  EXPECT_NEAR(u.standard_errors[0], 1.0 / std::sqrt(-curvature), 0.02 * u.standard_errors[0]);
  EXPECT_NEAR(u.sandwich_standard_errors[0], std::sqrt(spread) / -curvature,
              0.02 * u.sandwich_standard_errors[0]);
  EXPECT_DOUBLE_EQ(u.correlation[0][0], 1.0);
  EXPECT_EQ(u.curvature_evaluations, 3);
  // A narrower box around the estimate, as the uncertainty windows use: the same.
  const std::vector<double> narrow_lower = {45.0, 0.5, estimate[2] - 0.2},
                            narrow_upper = {45.0, 0.5, estimate[2] + 0.2};
  const TrajectoryLikelihood narrow = engine.Restricted(narrow_lower, narrow_upper);
  const Uncertainty n = EstimateUncertainty(narrow, estimate, {2}, narrow_lower, narrow_upper, {});
  EXPECT_NEAR(n.standard_errors[0], u.standard_errors[0], 1e-9 * u.standard_errors[0]);
}

// The cone as a user might write it: the same weights, no MembershipThreshold (so no
// exact profile), with r_obs and theta_obs declared thresholds or not.
class PlainCone final : public ObservationSpace {
 public:
  explicit PlainCone(bool declared) : declared_(declared) {}
  std::vector<ParameterSpec> parameters() const override {
    std::vector<ParameterSpec> specs = cone_.parameters();
    for (ParameterSpec& s : specs) s.kind = declared_ ? ParameterKind::kThreshold : ParameterKind::kSmooth;
    return specs;
  }
  bool MayIntersect(const SensedObstacle& o, std::span<const double> lower,
                    std::span<const double> upper) const override {
    return cone_.MayIntersect(o, lower, upper);
  }
  double Reach(std::span<const double> upper) const override { return cone_.Reach(upper); }
  std::unique_ptr<Membership> Bind(std::span<const double> p) const override { return cone_.Bind(p); }
  std::string name() const override { return "plain-cone"; }

 private:
  ConeObservationSpace cone_;
  bool declared_;
};

// A parameter the space declares a threshold is treated as one without an exact
// profile: the change-point cut, no standard error, the same interval as the exact
// cone's to the bisection's resolution; undeclared, it gets Wilks's cut and a
// difference-quotient "standard error" of the staircase.
TEST(UncertaintyTest, AThresholdDeclaredByTheSpaceIsTreatedAsOne) {
  const auto data = SmallData(0.6, 5);
  const std::vector<double> lower = {40.0, 0.5, 0.3}, upper = {50.0, 0.5, 0.9};
  const AgentModel paper = PaperAgentModel();
  const TrajectoryLikelihood exact(data, paper, lower, upper, OneThread());
  const std::vector<double> estimate = ProfileMaximum(data, {"r_obs", "p_obs"}, lower, upper);
  const Uncertainty reference = EstimateUncertainty(exact, estimate, {0, 2}, lower, upper, {});
  for (const bool declared : {true, false}) {
    AgentModel model = paper;
    model.observation = std::make_shared<ObservationModel>(std::make_shared<PlainCone>(declared));
    const TrajectoryLikelihood engine(data, model, lower, upper, OneThread());
    ASSERT_FALSE(HasThreshold(engine, 0, estimate));
    const Uncertainty u = EstimateUncertainty(engine, estimate, {0, 2}, lower, upper, {});
    EXPECT_TRUE(std::isfinite(u.standard_errors[1])) << declared;
    if (declared) {
      EXPECT_THAT(u.method, ::testing::HasSubstr("cut 3.68 nats below the maximum for r_obs"));
      EXPECT_TRUE(std::isnan(u.standard_errors[0]));
      EXPECT_NEAR(u.intervals[0].first, reference.intervals[0].first, 1e-3);
      EXPECT_NEAR(u.intervals[0].second, reference.intervals[0].second, 1e-3);
    } else {
      EXPECT_THAT(u.method, ::testing::HasSubstr("cut 1.92 nats for r_obs, p_obs (Wilks)"));
      EXPECT_TRUE(std::isfinite(u.standard_errors[0]));
    }
  }
}

// Over 50 seeded datasets, the 95% intervals of a joint (r_obs, theta_obs, p_obs) fit
// contain the truth at least 90% of the time, for each parameter. The fit is what a
// user runs: cem+profile from the middle of the bounds, intervals attached by
// FitObservationModel. Two properties hold on every dataset, not just on average:
//   - the reported estimate is at least as likely as the truth (it is the maximum,
//     or the profiles went on to it);
//   - where the truth's own log-likelihood is above the cut, every interval contains
//     it: the full profile at the truth's value is at least that likelihood.
TEST(UncertaintyTest, IntervalsCoverTheTruth) {
  const AgentModel model = PaperAgentModel();
  const std::vector<double> truth = {45.0, 0.5, 0.6};
  const std::vector<double> lower = {20.0, 0.25, 0.05}, upper = {90.0, 1.0, 1.0};
  const double cut = ProfileCut(0.95);
  int covered[3] = {0, 0, 0};
  for (int seed = 1; seed <= kDatasets; ++seed) {
    const auto data = testing::SmallPaperDataset({.r_obs = 45.0, .theta_obs = 0.5, .p_obs = 0.6,
                                                  .trajectories = 4, .max_steps = 1500,
                                                  .seed = static_cast<uint64_t>(seed)});
    FitOptions options;
    options.estimator = "cem+profile";
    options.parameters = {"r_obs", "theta_obs", "p_obs"};
    options.bounds = {{"r_obs", {lower[0], upper[0]}},
                      {"theta_obs", {lower[1], upper[1]}},
                      {"p_obs", {lower[2], upper[2]}}};
    options.estimator_options.seed = static_cast<uint64_t>(seed);
    options.likelihood.threads = 1;
    const FitResult fit = FitObservationModel(data, model, options);
    const TrajectoryLikelihood engine(data, model, lower, upper, options.likelihood);
    const double at_truth = engine.Evaluate(truth).log_likelihood;
    const double at_fit = engine.Evaluate(fit.estimate.params).log_likelihood;
    EXPECT_GE(at_fit, at_truth - kSameValueTolerance)
        << "seed " << seed << ": " << fit.estimate.summary.message;
    const auto& intervals = fit.estimate.intervals;
    ASSERT_EQ(intervals.size(), 3u);
    for (int k = 0; k < 3; ++k) {
      EXPECT_LE(intervals[k].first, fit.estimate.params[k]);
      EXPECT_GE(intervals[k].second, fit.estimate.params[k]);
      const bool in = intervals[k].first <= truth[k] && truth[k] <= intervals[k].second;
      covered[k] += in;
      if (at_truth >= at_fit - cut) {
        EXPECT_TRUE(in) << "seed " << seed << ", parameter " << k;
      }
    }
    // Standard errors for the smooth p_obs only (the cone's are a staircase).
    EXPECT_NEAR(fit.estimate.correlation[2][2], 1.0, 1e-12);
    EXPECT_GT(fit.estimate.standard_errors[2], 0.0);
    EXPECT_GT(fit.estimate.sandwich_standard_errors[2], 0.0);
  }
  for (int k = 0; k < 3; ++k) {
    std::cout << "coverage of " << k << ": " << covered[k] << " / " << kDatasets << "\n";
    EXPECT_GE(covered[k], kRequiredCoverage * kDatasets) << "parameter " << k;
  }
}

}  // namespace
}  // namespace glimpse
