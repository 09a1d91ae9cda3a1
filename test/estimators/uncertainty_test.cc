// Intervals and correlation of estimators/uncertainty.h: the cut against the
// chi-square quantile, and coverage over seeded datasets of a small scenario, fitted
// from the middle of the bounds.
#include "estimators/uncertainty.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <iostream>
#include <memory>

#include "estimators/observation_fit.h"
#include "models/agent_model.h"
#include "test/inference/small_paper_dataset.h"

namespace glimpse {
namespace {

constexpr int kDatasets = 50;
constexpr double kRequiredCoverage = 0.90;
// Two evaluations of one log-likelihood on engines with different boxes (nats).
constexpr double kSameValueTolerance = 1e-6;

TEST(ProfileCutTest, MatchesChiSquareQuantiles) {
  EXPECT_NEAR(ProfileCut(0.95), 3.841458820694124 / 2.0, 1e-9);
  EXPECT_NEAR(ProfileCut(0.99), 6.634896601021214 / 2.0, 1e-9);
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
// and the others' are those of the same fit with p_obs held at 1, the independent
// check (before, its gradient through the bound made every one of them NaN).
TEST(UncertaintyTest, AParameterOnItsBoundIsLeftOutOfTheHessian) {
  const AgentModel model = PaperAgentModel();
  const auto data = testing::SmallPaperDataset({.r_obs = 45.0, .theta_obs = 0.5, .p_obs = 1.0,
                                                .trajectories = 4, .max_steps = 1500, .seed = 2});
  const std::vector<double> lower = {20.0, 0.25, 0.3}, upper = {90.0, 1.0, 1.0};
  LikelihoodOptions likelihood;
  likelihood.threads = 1;
  const TrajectoryLikelihood engine(data, model, lower, upper, likelihood);
  FitOptions options;
  options.estimator = "profile";
  options.parameters = {"r_obs", "theta_obs", "p_obs"};
  options.bounds = {{"r_obs", {lower[0], upper[0]}},
                    {"theta_obs", {lower[1], upper[1]}},
                    {"p_obs", {lower[2], upper[2]}}};
  options.likelihood = likelihood;
  const FitResult fit = FitObservationModel(data, model, options);
  const std::vector<double>& estimate = fit.estimate.params;
  ASSERT_EQ(estimate[2], 1.0) << fit.estimate.summary.message;
  const Uncertainty joint = EstimateUncertainty(engine, estimate, {0, 1, 2}, lower, upper, {});
  const Uncertainty held = EstimateUncertainty(engine, estimate, {0, 1}, lower, upper, {});
  EXPECT_THAT(joint.method, ::testing::HasSubstr("without p_obs"));
  for (int k = 0; k < 2; ++k) {
    EXPECT_TRUE(std::isfinite(joint.standard_errors[k]) && joint.standard_errors[k] > 0) << k;
    EXPECT_DOUBLE_EQ(joint.standard_errors[k], held.standard_errors[k]) << k;
    EXPECT_DOUBLE_EQ(joint.sandwich_standard_errors[k], held.sandwich_standard_errors[k]) << k;
  }
  EXPECT_TRUE(std::isnan(joint.standard_errors[2]));
  EXPECT_TRUE(std::isnan(joint.correlation[0][2]));
  EXPECT_DOUBLE_EQ(joint.correlation[0][1], held.correlation[0][1]);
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
    for (int a = 0; a < 3; ++a) {
      EXPECT_NEAR(fit.estimate.correlation[a][a], 1.0, 1e-12);
      EXPECT_GT(fit.estimate.standard_errors[a], 0.0);
      EXPECT_GT(fit.estimate.sandwich_standard_errors[a], 0.0);
    }
  }
  for (int k = 0; k < 3; ++k) {
    std::cout << "coverage of " << k << ": " << covered[k] << " / " << kDatasets << "\n";
    EXPECT_GE(covered[k], kRequiredCoverage * kDatasets) << "parameter " << k;
  }
}

}  // namespace
}  // namespace glimpse
