// Intervals and correlation of estimators/uncertainty.h: the cut against the
// chi-square quantile, and coverage over seeded datasets of a small scenario.
#include "estimators/uncertainty.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <iostream>
#include <memory>

#include "estimators/profile_estimator.h"
#include "inference/simulator.h"

namespace glimpse {
namespace {

constexpr int kDatasets = 50;
constexpr double kRequiredCoverage = 0.90;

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

// Over 50 seeded datasets, the 95% intervals of a joint (r_obs, theta_obs, p_obs) fit
// contain the truth at least 90% of the time, for each parameter. The fit is the
// exact profile sweep started at the truth (the global search is tested elsewhere;
// this keeps the test in seconds).
TEST(UncertaintyTest, IntervalsCoverTheTruth) {
  const AgentModel model = PaperAgentModel();
  Scenario scenario = PaperScenario(45.0, 0.5, 0.6);
  scenario.trajectories = 4;
  scenario.max_steps = 1500;
  const std::vector<double> truth = {45.0, 0.5, 0.6};
  const std::vector<double> lower = {20.0, 0.25, 0.05}, upper = {90.0, 1.0, 1.0};
  int covered[3] = {0, 0, 0};
  for (int seed = 1; seed <= kDatasets; ++seed) {
    SimulationOptions sim;
    sim.seed = static_cast<uint64_t>(seed);
    sim.threads = 1;
    auto data = std::make_shared<const Dataset>(SimulateScenario(scenario, model, sim));
    LikelihoodOptions lo;
    lo.threads = 1;
    const TrajectoryLikelihood engine(data, model, lower, upper, lo);
    EstimationProblem problem;
    problem.names = {"r_obs", "theta_obs", "p_obs"};
    problem.estimated = {0, 1, 2};
    problem.lower = lower;
    problem.upper = upper;
    problem.start = truth;
    problem.objective = [&](const std::vector<double>& p) {
      return ObjectiveValue{engine.Evaluate(p).log_likelihood, 0.0};
    };
    problem.likelihood = &engine;
    const EstimateResult fit = ProfileEstimator().Estimate(problem, {});
    const Uncertainty u =
        EstimateUncertainty(engine, fit.params, problem.estimated, lower, upper, {});
    ASSERT_EQ(u.intervals.size(), 3u);
    for (int k = 0; k < 3; ++k) {
      EXPECT_LE(u.intervals[k].first, fit.params[k]);
      EXPECT_GE(u.intervals[k].second, fit.params[k]);
      covered[k] += u.intervals[k].first <= truth[k] && truth[k] <= u.intervals[k].second;
    }
    for (int a = 0; a < 3; ++a) {
      EXPECT_NEAR(u.correlation[a][a], 1.0, 1e-12);
      EXPECT_GT(u.standard_errors[a], 0.0);
      EXPECT_GT(u.sandwich_standard_errors[a], 0.0);
    }
  }
  for (int k = 0; k < 3; ++k) {
    std::cout << "coverage of " << k << ": " << covered[k] << " / " << kDatasets << "\n";
    EXPECT_GE(covered[k], kRequiredCoverage * kDatasets) << "parameter " << k;
  }
}

}  // namespace
}  // namespace glimpse
