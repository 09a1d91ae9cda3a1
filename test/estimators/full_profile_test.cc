// Tests for estimators/full_profile.h: the profile along r_obs against a brute-force
// maximisation over theta_obs and p_obs; the full interval against the conditional
// one; and the restart from an estimate that is not the maximum
// (estimators/uncertainty.h). Coverage over seeded datasets is in uncertainty_test.cc.
#include "estimators/full_profile.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <memory>
#include <string>
#include <vector>

#include "estimators/profile_estimator.h"
#include "estimators/uncertainty.h"
#include "inference/profile_likelihood.h"
#include "models/agent_model.h"
#include "test/inference/small_paper_dataset.h"

namespace glimpse {
namespace {

const std::vector<double> kTruth = {40.0, 0.45, 0.7};
const std::vector<double> kLower = {20.0, 0.25, 0.3};
const std::vector<double> kUpper = {70.0, 1.0, 1.0};
const std::vector<int> kAll = {0, 1, 2};
// The brute force's p_obs grids: coarse over the box, then fine around the best.
constexpr double kCoarseStep = 0.01;
constexpr double kFineStep = 1e-4;
// What a p_obs off by half the fine step costs, and more: the two maxima agree to this.
constexpr double kBruteForceTolerance = 1e-3;
// Interval ends found from different starts agree to this fraction of the width (the
// bisection resolution is 1%).
constexpr double kSameEndFraction = 0.03;

const TrajectoryLikelihood& Engine() {
  static const TrajectoryLikelihood engine = [] {
    const auto data = testing::SmallPaperDataset({.r_obs = kTruth[0], .theta_obs = kTruth[1],
                                                  .p_obs = kTruth[2], .trajectories = 6,
                                                  .max_steps = 1200, .seed = 1});
    LikelihoodOptions options;
    options.threads = 1;
    return TrajectoryLikelihood(data, PaperAgentModel(), kLower, kUpper, options);
  }();
  return engine;
}

const std::vector<double>& MaximumLikelihood() {
  static const std::vector<double> mle = [] {
    EstimationProblem problem;
    problem.objective = [](const std::vector<double>& p) {
      return ObjectiveValue{Engine().Evaluate(p).log_likelihood, 0.0};
    };
    problem.names = {"r_obs", "theta_obs", "p_obs"};
    problem.estimated = kAll;
    problem.lower = kLower;
    problem.upper = kUpper;
    problem.start = {42.0, 0.47, 0.6};
    problem.likelihood = &Engine();
    return ProfileEstimator().Estimate(problem, {}).params;
  }();
  return mle;
}

// max over theta_obs (exactly, its profile) and p_obs (on grids) with r_obs = r.
double BruteForceProfile(double r) {
  auto best_over_theta = [r](double p) {
    const ProfileCurve c = ExactProfile(Engine(), std::vector<double>{r, kTruth[1], p}, 1,
                                        kLower[1], kUpper[1]);
    return c.values[c.ArgMax()];
  };
  double best = -1e300, best_p = kLower[2];
  for (double p = kLower[2]; p <= kUpper[2]; p += kCoarseStep) {
    const double v = best_over_theta(p);
    if (v > best) best = v, best_p = p;
  }
  const double center = best_p;
  for (double p = std::max(kLower[2], center - kCoarseStep);
       p <= std::min(kUpper[2], center + kCoarseStep); p += kFineStep)
    best = std::max(best, best_over_theta(p));
  return best;
}

TEST(FullProfileTest, MatchesABruteForceMaximisationAlongRObs) {
  const Uncertainty u = EstimateUncertainty(Engine(), MaximumLikelihood(), kAll, kLower, kUpper, {});
  const auto [lo, hi] = u.intervals[0];
  FullProfile profile(Engine(), MaximumLikelihood(), kAll, kLower, kUpper, 0);
  // Inside the interval, at its ends, and beyond them (where the others must move most).
  const double half = 0.5 * (hi - lo);
  for (double r : {MaximumLikelihood()[0], lo + 0.25 * half, hi - 0.25 * half, lo - half,
                   hi + half}) {
    const double brute = BruteForceProfile(r);
    const double value = profile(r);
    EXPECT_NEAR(value, brute, kBruteForceTolerance) << "r_obs = " << r;
  }
  EXPECT_GT(profile.evaluations(), 0);
}

TEST(FullProfileTest, TheFullIntervalContainsTheConditionalOne) {
  UncertaintyOptions conditional;
  conditional.full_profile = false;
  const Uncertainty c =
      EstimateUncertainty(Engine(), MaximumLikelihood(), kAll, kLower, kUpper, conditional);
  const Uncertainty f = EstimateUncertainty(Engine(), MaximumLikelihood(), kAll, kLower, kUpper, {});
  EXPECT_EQ(c.profile_evaluations, 0);
  EXPECT_GT(f.profile_evaluations, 0);
  bool wider = false;
  for (int k = 0; k < 3; ++k) {
    EXPECT_LE(f.intervals[k].first, c.intervals[k].first) << k;
    EXPECT_GE(f.intervals[k].second, c.intervals[k].second) << k;
    wider = wider || f.intervals[k].first < c.intervals[k].first ||
            f.intervals[k].second > c.intervals[k].second;
  }
  // Where parameters trade off, re-optimising the others must widen some interval.
  EXPECT_TRUE(wider);
  EXPECT_TRUE(c.improved_estimate.empty());
}

// The p_obs interval ends where its profile crosses the cut: at or above it at the
// ends, below it 2% of the width beyond them (the ends are found to 1%).
TEST(FullProfileTest, ThePObsIntervalEndsWhereItsProfileCrossesTheCut) {
  const Uncertainty u = EstimateUncertainty(Engine(), MaximumLikelihood(), kAll, kLower, kUpper, {});
  ASSERT_TRUE(u.improved_estimate.empty());
  const double cut = Engine().Evaluate(MaximumLikelihood()).log_likelihood - ProfileCut(0.95);
  FullProfile profile(Engine(), MaximumLikelihood(), kAll, kLower, kUpper, 2);
  const auto [lo, hi] = u.intervals[2];
  const double beyond = 0.02 * (hi - lo);
  EXPECT_GE(profile(lo), cut - kBruteForceTolerance);
  EXPECT_GE(profile(hi), cut - kBruteForceTolerance);
  EXPECT_LT(profile(lo - beyond), cut);
  EXPECT_LT(profile(hi + beyond), cut);
}

TEST(FullProfileTest, AnEstimateShortOfTheMaximumIsImprovedAndTheIntervalsAgree) {
  const Uncertainty at_maximum =
      EstimateUncertainty(Engine(), MaximumLikelihood(), kAll, kLower, kUpper, {});
  // p_obs moved off its maximum by three interval half-widths.
  std::vector<double> off = MaximumLikelihood();
  off[2] += 1.5 * (at_maximum.intervals[2].second - at_maximum.intervals[2].first);
  const Uncertainty u = EstimateUncertainty(Engine(), off, kAll, kLower, kUpper, {});
  ASSERT_EQ(u.improved_estimate.size(), 3u);
  EXPECT_GT(u.improvement, ProfileCut(0.95));
  const double at_improved = Engine().Evaluate(u.improved_estimate).log_likelihood;
  const double at_mle = Engine().Evaluate(MaximumLikelihood()).log_likelihood;
  EXPECT_NEAR(at_improved - Engine().Evaluate(off).log_likelihood, u.improvement, 1e-6);
  EXPECT_GE(at_improved, at_mle - 1e-6);
  for (int k = 0; k < 3; ++k) {
    const double width = at_maximum.intervals[k].second - at_maximum.intervals[k].first;
    EXPECT_NEAR(u.intervals[k].first, at_maximum.intervals[k].first, kSameEndFraction * width) << k;
    EXPECT_NEAR(u.intervals[k].second, at_maximum.intervals[k].second, kSameEndFraction * width)
        << k;
  }
}

// With no restart allowed the higher point the profiles meet is still reported (a fit
// must never be left at a point its own intervals showed to be beaten).
TEST(FullProfileTest, AHigherPointIsReportedWithoutRestarts) {
  const Uncertainty at_maximum =
      EstimateUncertainty(Engine(), MaximumLikelihood(), kAll, kLower, kUpper, {});
  std::vector<double> off = MaximumLikelihood();
  off[2] += 1.5 * (at_maximum.intervals[2].second - at_maximum.intervals[2].first);
  UncertaintyOptions options;
  options.max_restarts = 0;
  const Uncertainty u = EstimateUncertainty(Engine(), off, kAll, kLower, kUpper, options);
  ASSERT_EQ(u.improved_estimate.size(), 3u);
  const double at_off = Engine().Evaluate(off).log_likelihood;
  const double at_improved = Engine().Evaluate(u.improved_estimate).log_likelihood;
  EXPECT_GT(u.improvement, ProfileCut(0.95));
  EXPECT_NEAR(at_improved - at_off, u.improvement, 1e-6);
  EXPECT_GE(at_improved, Engine().Evaluate(MaximumLikelihood()).log_likelihood - 1e-6);
  EXPECT_NE(u.method.find("max_restarts = 0"), std::string::npos) << u.method;
  // The intervals, cut from the lower value, contain the higher point.
  for (int k = 0; k < 3; ++k) {
    EXPECT_LE(u.intervals[k].first, u.improved_estimate[k]) << k;
    EXPECT_GE(u.intervals[k].second, u.improved_estimate[k]) << k;
  }
}

TEST(FullProfileTest, RejectsAParameterThatIsNotEstimated) {
  EXPECT_THROW(FullProfile(Engine(), MaximumLikelihood(), {0, 1}, kLower, kUpper, 2),
               std::invalid_argument);
}

}  // namespace
}  // namespace glimpse
