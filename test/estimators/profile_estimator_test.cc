// Tests for estimators/profile_estimator.h: recovery of a small simulated dataset's
// cone and p_obs by exact coordinate sweeps started near the truth, the invariants of
// the sweep over several datasets, BrentMaximum, and option validation.
#include "estimators/profile_estimator.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "estimators/observation_fit.h"
#include "inference/profile_likelihood.h"
#include "models/agent_model.h"
#include "test/inference/small_paper_dataset.h"

namespace glimpse {
namespace {

using ::testing::HasSubstr;

// Recovery on an 8-trajectory dataset: relative for the cone, absolute for p_obs.
constexpr double kConeRelativeTolerance = 0.005;
constexpr double kDetectionTolerance = 0.05;
// Two evaluations of one log-likelihood that may sum in a different order.
constexpr double kSameValueRelativeTolerance = 1e-9;
constexpr double kLineSearchTolerance = 1e-8;

const std::vector<double> kTruth = {40.0, 0.45, 0.7};
const std::vector<double> kLower = {20.0, 0.25, 0.3};
const std::vector<double> kUpper = {70.0, 1.0, 1.0};
const std::vector<double> kNearTruth = {42.0, 0.47, 0.6};

std::shared_ptr<const Dataset> SmallData(uint64_t seed) {
  return testing::SmallPaperDataset({.r_obs = kTruth[0], .theta_obs = kTruth[1],
                                     .p_obs = kTruth[2], .trajectories = 8, .max_steps = 1500,
                                     .seed = seed});
}

// One thread: the datasets are small, and a second thread only waits on a busy machine.
TrajectoryLikelihood MakeEngine(std::shared_ptr<const Dataset> data) {
  LikelihoodOptions options;
  options.threads = 1;
  return TrajectoryLikelihood(std::move(data), PaperAgentModel(), kLower, kUpper, options);
}

EstimationProblem JointProblem(const TrajectoryLikelihood& engine,
                               const std::vector<double>& start = kNearTruth) {
  EstimationProblem p;
  p.objective = LikelihoodObjective(engine);
  p.names = {"r_obs", "theta_obs", "p_obs"};
  p.estimated = {0, 1, 2};
  p.lower = kLower;
  p.upper = kUpper;
  p.start = start;
  p.likelihood = &engine;
  return p;
}

void ExpectRecovers(const std::vector<double>& params, const std::string& report) {
  EXPECT_NEAR(params[0], kTruth[0], kConeRelativeTolerance * kTruth[0]) << report;
  EXPECT_NEAR(params[1], kTruth[1], kConeRelativeTolerance * kTruth[1]) << report;
  EXPECT_NEAR(params[2], kTruth[2], kDetectionTolerance) << report;
}

TEST(ProfileEstimatorTest, RecoversTheParametersFromNearTheTruth) {
  const auto engine = MakeEngine(SmallData(1));
  const EstimateResult r = ProfileEstimator().Estimate(JointProblem(engine), {});
  const std::string report = r.summary.FullReport();
  ASSERT_EQ(r.params.size(), 3u);
  ExpectRecovers(r.params, report);
  EXPECT_EQ(r.summary.estimator, "profile");
  EXPECT_EQ(r.summary.termination, TerminationType::kConverged) << report;
  // The reported value is the likelihood at the estimate, and beats the truth's.
  const double at_estimate = engine.Evaluate(r.params).log_likelihood;
  EXPECT_NEAR(r.log_likelihood, at_estimate, kSameValueRelativeTolerance * std::abs(at_estimate));
  EXPECT_EQ(r.summary.final_value, r.log_likelihood);
  const double at_truth = engine.Evaluate(kTruth).log_likelihood;
  EXPECT_GE(r.log_likelihood, at_truth) << report;
  EXPECT_GT(r.log_likelihood, r.summary.initial_value);
}

// Over several datasets: every sweep is exact along its axis, so the trace never goes
// down, and the estimate is within the recovery tolerance. (The sweep maximises one
// coordinate at a time: on some of these datasets it stops, or crawls, on the
// diagonal ridge the r_obs/theta_obs crossings make, below the truth's value; what it
// returns is then a coordinate-wise maximum, not the joint one.)
TEST(ProfileEstimatorTest, SweepsNeverLoseAndLandNearTheTruth) {
  int converged = 0;
  for (uint64_t seed : {1, 2, 3, 4}) {
    const auto engine = MakeEngine(SmallData(seed));
    const EstimateResult r = ProfileEstimator().Estimate(JointProblem(engine), {});
    const std::string report = "seed " + std::to_string(seed) + ": " + r.summary.FullReport();
    ExpectRecovers(r.params, report);
    ASSERT_FALSE(r.summary.trace.empty());
    EXPECT_EQ(r.summary.trace.size(), static_cast<size_t>(r.summary.iterations));
    EXPECT_GE(r.summary.trace.front().best_value, r.summary.initial_value) << report;
    for (size_t k = 1; k < r.summary.trace.size(); ++k)
      EXPECT_GE(r.summary.trace[k].best_value, r.summary.trace[k - 1].best_value) << report;
    EXPECT_EQ(r.summary.trace.back().best_value, r.log_likelihood);
    if (r.summary.termination == TerminationType::kConverged) {
      ++converged;
      // A coordinate-wise maximum: no threshold axis offers more.
      for (int i = 0; i < 2; ++i) {
        const ProfileCurve c = ExactProfile(engine, r.params, i, kLower[i], kUpper[i]);
        EXPECT_LE(c.values[c.ArgMax()],
                  r.log_likelihood + kSameValueRelativeTolerance * std::abs(r.log_likelihood))
            << "axis " << i << ", " << report;
      }
    }
  }
  // The coordinate-wise check above must have run, not only been possible.
  EXPECT_GE(converged, 3);
}

// A small window widens until the best piece lies inside it: from a start 5 and 0.05
// off, sweeping 0.1% of the box at first, the sweeps still reach the same maximum as
// sweeps over the whole box.
TEST(ProfileEstimatorTest, AWindowedSweepWidensToTheSameMaximum) {
  const TrajectoryLikelihood engine = MakeEngine(SmallData(1));
  const std::vector<double> far = {kTruth[0] + 5.0, kTruth[1] - 0.05, 0.6};
  ProfileEstimator::Options windowed;
  windowed.threshold_window = 1e-3;
  const EstimateResult whole = ProfileEstimator().Estimate(JointProblem(engine, far), {});
  const EstimateResult local = ProfileEstimator(windowed).Estimate(JointProblem(engine, far), {});
  EXPECT_NEAR(local.log_likelihood, whole.log_likelihood,
              kSameValueRelativeTolerance * std::abs(whole.log_likelihood));
  for (int i = 0; i < 2; ++i)
    EXPECT_NEAR(local.params[i], kTruth[i], kConeRelativeTolerance * kTruth[i]) << i;
}

TEST(ProfileEstimatorTest, FixedParametersStayFixed) {
  const auto engine = MakeEngine(SmallData(1));
  EstimationProblem p = JointProblem(engine, {42.0, 0.45, 0.7});
  p.estimated = {0};  // r_obs alone: one exact profile finds it
  const EstimateResult r = ProfileEstimator().Estimate(p, {});
  EXPECT_EQ(r.params[1], 0.45);
  EXPECT_EQ(r.params[2], 0.7);
  EXPECT_NEAR(r.params[0], kTruth[0], kConeRelativeTolerance * kTruth[0]);
  EXPECT_EQ(r.params[0], ExactProfile(engine, std::vector<double>{42.0, 0.45, 0.7}, 0, kLower[0], kUpper[0]).Best());
  EXPECT_EQ(r.summary.termination, TerminationType::kConverged);
}

TEST(ProfileEstimatorTest, IsDeterministic) {
  const auto engine = MakeEngine(SmallData(2));
  ProfileEstimator::Options o;
  o.max_sweeps = 4;
  const EstimateResult a = ProfileEstimator(o).Estimate(JointProblem(engine), {});
  const EstimateResult b = ProfileEstimator(o).Estimate(JointProblem(engine), {});
  EXPECT_EQ(a.params, b.params);
  EXPECT_EQ(a.log_likelihood, b.log_likelihood);
  EXPECT_EQ(a.summary.evaluations, b.summary.evaluations);
}

TEST(ProfileEstimatorTest, RespectsTheEvaluationBudget) {
  const auto engine = MakeEngine(SmallData(2));
  EstimatorOptions options;
  options.max_evaluations = 50;
  const EstimateResult r = ProfileEstimator().Estimate(JointProblem(engine), options);
  EXPECT_EQ(r.summary.termination, TerminationType::kMaxEvaluations) << r.summary.FullReport();
  // A sweep is finished before the budget is checked: at most one sweep over.
  EXPECT_LT(r.summary.evaluations, 50 + 60);
  // A budget spent before the first sweep ends says so, not "converged": one
  // evaluation (the start) once broke the sweep off and then reported convergence.
  for (const int budget : {1, 2}) {
    options.max_evaluations = budget;
    const EstimateResult early = ProfileEstimator().Estimate(JointProblem(engine), options);
    EXPECT_EQ(early.summary.termination, TerminationType::kMaxEvaluations)
        << budget << ": " << early.summary.FullReport();
  }
}

// ... but a run that converged on its last evaluation of the budget has converged: the
// budget check must not take a finished sweep for a cut one.
TEST(ProfileEstimatorTest, ConvergenceOnTheBudgetsLastEvaluationIsConvergence) {
  const auto engine = MakeEngine(SmallData(1));
  for (const std::vector<int>& estimated : {std::vector<int>{0}, std::vector<int>{0, 1, 2}}) {
    EstimationProblem p = JointProblem(engine, {42.0, 0.45, 0.7});
    p.estimated = estimated;
    const EstimateResult free = ProfileEstimator().Estimate(p, {});
    ASSERT_EQ(free.summary.termination, TerminationType::kConverged) << free.summary.FullReport();
    EstimatorOptions exact;
    exact.max_evaluations = free.summary.evaluations;
    const EstimateResult tight = ProfileEstimator().Estimate(p, exact);
    EXPECT_EQ(tight.summary.termination, TerminationType::kConverged)
        << estimated.size() << ": " << tight.summary.FullReport();
    EXPECT_EQ(tight.params, free.params);
    EXPECT_EQ(tight.summary.evaluations, free.summary.evaluations);
  }
}

// Brent's line search finds a local maximum of its bracket. On p_obs in [0.3, 1] it
// starts golden-ratio in, at 0.567, inside the basin of a low mode at 0.5; the start,
// 0.95, is the top of the higher one. The sweep must not hand back the lower mode.
TEST(ProfileEstimatorTest, ASweepThatWouldLoseIsUndone) {
  const auto engine = MakeEngine(SmallData(1));
  EstimationProblem p = JointProblem(engine, {40.0, 0.45, 0.95});
  p.estimated = {2};
  p.objective = [](const std::vector<double>& x) {
    const double low = -10.0 * (x[2] - 0.5) * (x[2] - 0.5);
    const double high = 1.0 - 400.0 * (x[2] - 0.95) * (x[2] - 0.95);
    return ObjectiveValue{std::max(low, high), 0.0};
  };
  // The line search alone lands on the low mode, below the start's value of 1.
  int evaluations = 0;
  const double line = BrentMaximum([&](double v) { return p.objective({40.0, 0.45, v}).value; },
                                   0.3, 1.0, kLineSearchTolerance, &evaluations);
  ASSERT_NEAR(line, 0.5, 1e-6);
  const EstimateResult r = ProfileEstimator().Estimate(p, {});
  EXPECT_EQ(r.params[2], 0.95) << r.summary.FullReport();
  EXPECT_EQ(r.log_likelihood, 1.0);
  EXPECT_EQ(r.summary.termination, TerminationType::kConverged) << r.summary.FullReport();
}

// The same trap under the likelihood, all three estimated: the bimodal term in p_obs
// dominates and is constant along the cone's parameters, so the threshold sweeps still
// climb. A losing sweep keeps their moves and undoes only the line search's.
TEST(ProfileEstimatorTest, ALosingSweepKeepsItsThresholdMoves) {
  const auto engine = MakeEngine(SmallData(1));
  const auto bumps = [](double p) {
    return 1e6 * std::max(-10.0 * (p - 0.5) * (p - 0.5), 1.0 - 400.0 * (p - 0.95) * (p - 0.95));
  };
  EstimationProblem p = JointProblem(engine, {kNearTruth[0], kNearTruth[1], 0.95});
  p.objective = [&engine, bumps](const std::vector<double>& x) {
    return ObjectiveValue{engine.Evaluate(x).log_likelihood + bumps(x[2]), 0.0};
  };
  const double at_start = p.objective(p.start).value;
  const EstimateResult r = ProfileEstimator().Estimate(p, {});
  const std::string report = r.summary.FullReport();
  EXPECT_NEAR(r.params[2], 0.95, 1e-3) << report;
  EXPECT_NEAR(r.params[0], kTruth[0], kConeRelativeTolerance * kTruth[0]) << report;
  EXPECT_NEAR(r.params[1], kTruth[1], kConeRelativeTolerance * kTruth[1]) << report;
  EXPECT_GT(r.log_likelihood, at_start);
  for (size_t k = 1; k < r.summary.trace.size(); ++k)
    EXPECT_GE(r.summary.trace[k].best_value, r.summary.trace[k - 1].best_value) << k;
}

// ---------------------------------------------------------------------------------
// BrentMaximum.

TEST(BrentMaximumTest, FindsTheMaximumOfASmoothFunctionInFewEvaluations) {
  int evaluations = 0;
  const auto f = [&](double x) { return -(x - 1.234) * (x - 1.234) + 0.1 * std::sin(x); };
  // The maximiser of f: f'(x) = -2 (x - 1.234) + 0.1 cos x = 0, by Newton.
  double x_star = 1.234;
  for (int k = 0; k < 50; ++k)
    x_star -= (-2.0 * (x_star - 1.234) + 0.1 * std::cos(x_star)) / (-2.0 - 0.1 * std::sin(x_star));
  int counted = 0;
  const double x = BrentMaximum(
      [&](double v) {
        ++counted;
        return f(v);
      },
      -3.0, 5.0, kLineSearchTolerance, &evaluations);
  EXPECT_NEAR(x, x_star, kLineSearchTolerance);
  EXPECT_EQ(evaluations, counted);  // every call is counted
  // Golden section alone would shrink the bracket by 0.618 per evaluation; the
  // parabolic steps converge superlinearly on a smooth maximum.
  const int golden = 2 + static_cast<int>(std::ceil(std::log(8.0 / kLineSearchTolerance) /
                                                    std::log(0.5 * (1.0 + std::sqrt(5.0)))));
  EXPECT_LT(evaluations, golden / 2) << "golden section: " << golden;
}

TEST(BrentMaximumTest, AddsToTheCounterAndHandlesMaximaAtTheBounds) {
  int evaluations = 10;
  const double hi =
      BrentMaximum([](double v) { return v; }, 0.0, 1.0, kLineSearchTolerance, &evaluations);
  EXPECT_NEAR(hi, 1.0, kLineSearchTolerance);
  EXPECT_GT(evaluations, 10 + 2);
  int more = 0;
  const double lo = BrentMaximum([](double v) { return -v; }, 0.0, 1.0, kLineSearchTolerance, &more);
  EXPECT_NEAR(lo, 0.0, kLineSearchTolerance);
  // A kink the parabolas cannot fit: golden steps still close the bracket on it.
  int kinked = 0;
  const double k = BrentMaximum([](double v) { return -std::abs(v - 0.3); }, 0.0, 1.0,
                                kLineSearchTolerance, &kinked);
  EXPECT_NEAR(k, 0.3, kLineSearchTolerance);
  // A tolerance wider than the bracket: the first point, golden ratio into it.
  int few = 0;
  const double coarse = BrentMaximum([](double v) { return -(v - 0.9) * (v - 0.9); }, 0.0,
                                     1.0, 4.0, &few);
  EXPECT_EQ(few, 1);
  EXPECT_NEAR(coarse, 0.382, 1e-3);
}

// ---------------------------------------------------------------------------------
// Validation.

std::string WhyInvalid(const ProfileEstimator::Options& o) {
  std::string why;
  EXPECT_FALSE(o.IsValid(&why));
  return why;
}

TEST(ProfileEstimatorTest, OptionsValidationNamesTheOption) {
  ProfileEstimator::Options o;
  std::string why;
  EXPECT_TRUE(o.IsValid(&why));
  o.max_sweeps = 0;
  EXPECT_THAT(WhyInvalid(o), HasSubstr("max_sweeps"));
  o = {};
  o.tolerance = 0.0;
  EXPECT_THAT(WhyInvalid(o), HasSubstr("tolerance must be > 0"));
  EXPECT_THAT(WhyInvalid(o), ::testing::Not(HasSubstr("golden")));
  o = {};
  o.line_search_tolerance = -1.0;
  EXPECT_THAT(WhyInvalid(o), HasSubstr("line_search_tolerance"));
  o = {};
  o.tolerance = std::nan("");
  EXPECT_THAT(WhyInvalid(o), HasSubstr("tolerance"));
  o = {};
  o.threshold_window = 0.0;
  EXPECT_THAT(WhyInvalid(o), HasSubstr("threshold_window"));
}

TEST(ProfileEstimatorTest, EstimateRefusesBadOptionsAndAMissingEngine) {
  const auto engine = MakeEngine(SmallData(1));
  ProfileEstimator::Options o;
  o.max_sweeps = 0;
  try {
    ProfileEstimator(o).Estimate(JointProblem(engine), {});
    FAIL() << "max_sweeps = 0 was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_THAT(std::string(e.what()), HasSubstr("profile: max_sweeps"));
  }
  EstimationProblem p = JointProblem(engine);
  p.likelihood = nullptr;
  try {
    ProfileEstimator().Estimate(p, {});
    FAIL() << "a problem without its engine was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_THAT(std::string(e.what()), HasSubstr("profile"));
    EXPECT_THAT(std::string(e.what()), HasSubstr("EstimationProblem::likelihood"));
  }
}

}  // namespace
}  // namespace glimpse
