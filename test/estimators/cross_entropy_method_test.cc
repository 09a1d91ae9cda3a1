// Tests for estimators/cross_entropy_method.h (through the Estimator interface of
// estimators/estimator.h) and for the fitting glue of estimators/observation_fit.h.
#include "estimators/cross_entropy_method.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "estimators/observation_fit.h"
#include "models/agent_model.h"
#include "test/inference/small_paper_dataset.h"

namespace glimpse {
namespace {

using ::testing::HasSubstr;

constexpr double kQuadraticTolerance = 1e-4;
// Relative accuracy expected on the cone parameters of a 30-trajectory dataset.
constexpr double kRecoveryRelativeTolerance = 0.005;
// Two evaluations of one log-likelihood that may sum in a different order.
constexpr double kSameValueRelativeTolerance = 1e-9;

// A smooth concave quadratic in (a, c) with its maximum at (1.3, -0.7); b is fixed.
const std::vector<double> kOptimum = {1.3, -0.7};

EstimationProblem QuadraticProblem() {
  EstimationProblem p;
  p.objective = [](const std::vector<double>& x) {
    const double da = x[0] - kOptimum[0], dc = x[2] - kOptimum[1];
    // b enters the value but is held fixed, so it must stay at its start value.
    return ObjectiveValue{-(da * da + 4.0 * dc * dc + 0.5 * da * dc) - x[1], 0.0};
  };
  p.names = {"a", "b", "c"};
  p.estimated = {0, 2};
  p.lower = {-5.0, 0.0, -5.0};
  p.upper = {5.0, 1.0, 5.0};
  p.start = {3.0, 0.25, 2.0};
  return p;
}

EstimatorOptions Budget(uint64_t seed = 1, int evaluations = 20000) {
  EstimatorOptions o;
  o.seed = seed;
  o.max_evaluations = evaluations;
  return o;
}

// The default improvement_tolerance (0.05) is in nats of a log-likelihood; this toy's
// whole range near the optimum is smaller, so it asks for every gain.
CrossEntropyMethod::Options EveryGain() {
  CrossEntropyMethod::Options o;
  o.improvement_tolerance = 1e-12;
  return o;
}

TEST(CrossEntropyMethodTest, MaximisesASmoothQuadratic) {
  const EstimateResult r =
      CrossEntropyMethod(EveryGain()).Estimate(QuadraticProblem(), Budget());
  ASSERT_EQ(r.params.size(), 3u);
  EXPECT_NEAR(r.params[0], kOptimum[0], kQuadraticTolerance);
  EXPECT_NEAR(r.params[2], kOptimum[1], kQuadraticTolerance);
  EXPECT_EQ(r.params[1], 0.25);  // the fixed parameter is untouched
  EXPECT_EQ(r.log_likelihood, r.summary.final_value);
  EXPECT_NEAR(r.log_likelihood, -0.25, 1e-7);
  EXPECT_EQ(r.summary.estimator, "cem");
  EXPECT_NE(r.summary.termination, TerminationType::kFailure);
  EXPECT_LE(r.summary.evaluations, 20000);
  EXPECT_EQ(r.summary.trace.size(), static_cast<size_t>(r.summary.iterations));
  // The trace's best value never decreases.
  for (size_t k = 1; k < r.summary.trace.size(); ++k)
    EXPECT_GE(r.summary.trace[k].best_value, r.summary.trace[k - 1].best_value);
}

TEST(CrossEntropyMethodTest, DriftFloorLetsTheMeanTravelPastItsStartingWidth) {
  // One smooth coordinate, the optimum 0.8 of the box away from the start and the
  // initial std 1% of the box: with the std halving each iteration the mean can travel
  // only about the sum of the stds (a few percent of the box) and converges on the
  // slope; with the drift floor the std keeps pace with the mean and it gets there.
  EstimationProblem p;
  p.objective = [](const std::vector<double>& x) {
    return ObjectiveValue{-1e4 * (x[0] - 0.9) * (x[0] - 0.9), 0.0};
  };
  p.names = {"p"};
  p.estimated = {0};
  p.lower = {0.0};
  p.upper = {1.0};
  p.start = {0.1};
  CrossEntropyMethod::Options o;
  o.initial_std_fraction = 0.01;
  o.drift_floor = false;
  const EstimateResult frozen = CrossEntropyMethod(o).Estimate(p, Budget());
  EXPECT_GT(std::abs(frozen.params[0] - 0.9), 0.5);
  EXPECT_EQ(frozen.summary.termination, TerminationType::kConverged);  // prematurely
  o.drift_floor = true;
  const EstimateResult r = CrossEntropyMethod(o).Estimate(p, Budget());
  EXPECT_NEAR(r.params[0], 0.9, 1e-2);  // 1 nat below the top is 0.01 away
}

TEST(CrossEntropyMethodTest, SameSeedGivesTheSameResult) {
  const EstimateResult a = CrossEntropyMethod().Estimate(QuadraticProblem(), Budget(7, 3000));
  const EstimateResult b = CrossEntropyMethod().Estimate(QuadraticProblem(), Budget(7, 3000));
  EXPECT_EQ(a.params, b.params);
  EXPECT_EQ(a.log_likelihood, b.log_likelihood);
  EXPECT_EQ(a.summary.evaluations, b.summary.evaluations);
  EXPECT_EQ(a.summary.iterations, b.summary.iterations);
  const EstimateResult c = CrossEntropyMethod().Estimate(QuadraticProblem(), Budget(8, 3000));
  EXPECT_NE(a.params, c.params);
}

TEST(CrossEntropyMethodTest, RespectsTheEvaluationBudget) {
  const EstimateResult r = CrossEntropyMethod().Estimate(QuadraticProblem(), Budget(1, 100));
  EXPECT_LE(r.summary.evaluations, 100);
  EXPECT_EQ(r.summary.termination, TerminationType::kMaxEvaluations);
}

TEST(CrossEntropyMethodTest, ReportsFailureWhenEveryValueIsNonFinite) {
  EstimationProblem p = QuadraticProblem();
  p.objective = [](const std::vector<double>&) {
    return ObjectiveValue{-std::numeric_limits<double>::infinity(), 0.0};
  };
  const EstimateResult r = CrossEntropyMethod().Estimate(p, Budget(1, 5000));
  EXPECT_EQ(r.summary.termination, TerminationType::kFailure);
  EXPECT_EQ(r.summary.non_finite_evaluations, r.summary.evaluations);
}

// An objective that depends on the iteration only: the start scores 0 and every point
// of iteration n scores n x gain (n from 1), so the best gains exactly `gain` per
// iteration whatever is drawn.
EstimationProblem RisingProblem(double gain, int population) {
  EstimationProblem p = QuadraticProblem();
  auto calls = std::make_shared<int>(0);
  p.objective = [calls, gain, population](const std::vector<double>&) {
    const int iteration = (*calls + population - 1) / population;
    ++*calls;
    return ObjectiveValue{gain * iteration, 0.0};
  };
  return p;
}

// README: CEM stops when "a best that gained less than 0.05 nats in 12 iterations".
// A climb of 0.04 nats per iteration gains 0.48 nats in any 12: it must go on.
TEST(CrossEntropyMethodTest, ASlowSteadyClimbIsNotStoppedForNoImprovement) {
  CrossEntropyMethod::Options o;
  o.max_iterations = 30;
  ASSERT_LT(0.04, o.improvement_tolerance);
  const EstimateResult r =
      CrossEntropyMethod(o).Estimate(RisingProblem(0.04, o.population), Budget());
  EXPECT_EQ(r.summary.termination, TerminationType::kMaxIterations) << r.summary.message;
  EXPECT_EQ(r.summary.iterations, 30);
  EXPECT_NEAR(r.log_likelihood, 30 * 0.04, 1e-12);
}

TEST(CrossEntropyMethodTest, AFlatObjectiveStopsAfterPatienceIterations) {
  CrossEntropyMethod::Options o;
  o.max_iterations = 30;
  const EstimateResult r =
      CrossEntropyMethod(o).Estimate(RisingProblem(0.0, o.population), Budget());
  EXPECT_EQ(r.summary.termination, TerminationType::kNoImprovement) << r.summary.message;
  EXPECT_EQ(r.summary.iterations, o.patience);
  EXPECT_THAT(r.summary.message, HasSubstr("12 iterations"));
  // Gaining just over the tolerance in `patience` iterations goes on; just under stops.
  const double per_iteration = o.improvement_tolerance / o.patience;
  const EstimateResult above =
      CrossEntropyMethod(o).Estimate(RisingProblem(1.1 * per_iteration, o.population), Budget());
  EXPECT_EQ(above.summary.termination, TerminationType::kMaxIterations) << above.summary.message;
  const EstimateResult below =
      CrossEntropyMethod(o).Estimate(RisingProblem(0.9 * per_iteration, o.population), Budget());
  EXPECT_EQ(below.summary.termination, TerminationType::kNoImprovement);
  EXPECT_EQ(below.summary.iterations, o.patience);
}

// ---------------------------------------------------------------------------------
// Validation.

std::string EstimateError(const EstimationProblem& p, const EstimatorOptions& o,
                          const CrossEntropyMethod::Options& cem = {}) {
  try {
    CrossEntropyMethod(cem).Estimate(p, o);
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(CrossEntropyMethodTest, EmptyBoundsNameTheParameter) {
  EstimationProblem p = QuadraticProblem();
  p.lower[2] = p.upper[2] = 1.0;
  p.start[2] = 1.0;
  const std::string error = EstimateError(p, Budget());
  EXPECT_THAT(error, HasSubstr("bounds for c"));
  EXPECT_THAT(error, HasSubstr("cem"));
}

TEST(CrossEntropyMethodTest, StartOutsideTheBoundsIsNamed) {
  EstimationProblem p = QuadraticProblem();
  p.start[0] = 7.0;
  EXPECT_THAT(EstimateError(p, Budget()), HasSubstr("start a = 7 is outside"));
}

TEST(CrossEntropyMethodTest, NoParameterToEstimate) {
  EstimationProblem p = QuadraticProblem();
  p.estimated.clear();
  EXPECT_THAT(EstimateError(p, Budget()), HasSubstr("no parameter to estimate"));
}

TEST(CrossEntropyMethodTest, OtherProblemFaults) {
  EstimationProblem p = QuadraticProblem();
  p.estimated = {0, 0};
  EXPECT_THAT(EstimateError(p, Budget()), HasSubstr("a is listed twice"));
  p = QuadraticProblem();
  p.lower.pop_back();
  EXPECT_THAT(EstimateError(p, Budget()), HasSubstr("one entry per parameter"));
  p = QuadraticProblem();
  p.objective = nullptr;
  EXPECT_THAT(EstimateError(p, Budget()), HasSubstr("no objective"));
}

TEST(CrossEntropyMethodTest, ZeroEvaluationBudgetIsRejected) {
  EXPECT_THAT(EstimateError(QuadraticProblem(), Budget(1, 0)), HasSubstr("max_evaluations"));
}

TEST(CrossEntropyMethodTest, OptionsValidationNamesTheOption) {
  auto why_invalid = [](CrossEntropyMethod::Options o) {
    std::string why;
    EXPECT_FALSE(o.IsValid(&why));
    return why;
  };
  CrossEntropyMethod::Options o;
  std::string why;
  EXPECT_TRUE(o.IsValid(&why));
  o.elite_fraction = 1.5;
  EXPECT_THAT(why_invalid(o), HasSubstr("elite_fraction"));
  // Estimate refuses the same options with the same message.
  EXPECT_THAT(EstimateError(QuadraticProblem(), Budget(), o), HasSubstr("elite_fraction"));
  o = {};
  o.population = 1;
  EXPECT_THAT(why_invalid(o), HasSubstr("population"));
  o = {};
  o.smoothing = 0.0;
  EXPECT_THAT(why_invalid(o), HasSubstr("smoothing"));
  o = {};
  o.std_smoothing = 1.5;
  EXPECT_THAT(why_invalid(o), HasSubstr("std_smoothing"));
  o = {};
  o.initial_std_fraction = 0.0;
  EXPECT_THAT(why_invalid(o), HasSubstr("initial_std_fraction"));
  o = {};
  o.patience = 0;
  EXPECT_THAT(why_invalid(o), HasSubstr("patience"));
  // Once accepted: NaN stopped every run after `patience` iterations as "no
  // improvement", a floor at the tolerance made convergence impossible, and an
  // infinite spread rejected every draw.
  o = {};
  o.improvement_tolerance = std::nan("");
  EXPECT_THAT(why_invalid(o), HasSubstr("improvement_tolerance"));
  o.improvement_tolerance = -1.0;
  EXPECT_THAT(why_invalid(o), HasSubstr("improvement_tolerance"));
  o = {};
  o.min_std_fraction = o.tolerance;
  EXPECT_THAT(why_invalid(o), HasSubstr("min_std_fraction"));
  o = {};
  o.initial_std_fraction = std::numeric_limits<double>::infinity();
  EXPECT_THAT(why_invalid(o), HasSubstr("initial_std_fraction"));
}

TEST(EstimatorFactoryTest, KnowsCemAndListsItForUnknownNames) {
  EXPECT_EQ(MakeEstimator("cem")->name(), "cem");
  try {
    MakeEstimator("newton");
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_THAT(std::string(e.what()), HasSubstr("newton"));
    EXPECT_THAT(std::string(e.what()), HasSubstr("cem"));
  }
}

// ---------------------------------------------------------------------------------
// Recovering the cone of a simulated dataset (estimators/observation_fit.h).

std::shared_ptr<const Dataset> SimulatedData(int trajectories, int max_steps) {
  return testing::SmallPaperDataset({.r_obs = 50.0, .theta_obs = 0.45, .p_obs = 0.75,
                                     .trajectories = trajectories, .max_steps = max_steps,
                                     .seed = 2025, .threads = 2});
}

TEST(FitObservationModelTest, RecoversTheConeOfASimulatedDataset) {
  const auto data = SimulatedData(30, 5000);
  FitOptions options;
  options.estimator_options.seed = 3;
  options.likelihood.threads = 2;
  const FitResult fit = FitObservationModel(data, PaperAgentModel(), options);
  ASSERT_EQ(fit.names, (std::vector<std::string>{"r_obs", "theta_obs", "p_obs"}));
  EXPECT_EQ(fit.estimated, (std::vector<std::string>{"r_obs", "theta_obs"}));
  const auto& p = fit.estimate.params;
  EXPECT_NEAR(p[0], 50.0, kRecoveryRelativeTolerance * 50.0) << fit.estimate.summary.FullReport();
  EXPECT_NEAR(p[1], 0.45, kRecoveryRelativeTolerance * 0.45) << fit.estimate.summary.FullReport();
  EXPECT_EQ(p[2], 0.75);  // fixed at the recorded truth
  // The engine's report at the estimate is the value the estimator saw (to rounding:
  // the fit may evaluate on an engine restricted to a smaller box).
  const double value = fit.estimate.log_likelihood;
  EXPECT_NEAR(fit.at_estimate.log_likelihood, value, kSameValueRelativeTolerance * std::abs(value));
  // The estimate is at least as likely as the truth.
  const TrajectoryLikelihood engine(data, PaperAgentModel(), {10.0, 0.1, 0.75},
                                    {125.0, 1.25, 0.75}, options.likelihood);
  const double at_truth = engine.Evaluate(std::vector<double>{50.0, 0.45, 0.75}).log_likelihood;
  EXPECT_GE(value, at_truth - kSameValueRelativeTolerance * std::abs(at_truth));
}

std::string FitError(std::shared_ptr<const Dataset> data, const FitOptions& options) {
  try {
    FitObservationModel(std::move(data), PaperAgentModel(), options);
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(FitObservationModelTest, UnknownParameterIsNamed) {
  FitOptions options;
  options.parameters = {"r_obs", "range"};
  const std::string error = FitError(SimulatedData(2, 50), options);
  EXPECT_THAT(error, HasSubstr("'range'"));
  EXPECT_THAT(error, HasSubstr("theta_obs"));  // lists what the model has
  options = {};
  options.bounds["radius"] = {1.0, 2.0};
  EXPECT_THAT(FitError(SimulatedData(2, 50), options), HasSubstr("'radius'"));
}

TEST(FitObservationModelTest, MissingTruthOfAFixedParameterIsNamed) {
  Dataset data = *SimulatedData(2, 50);
  data.info.truth.erase("p_obs");
  const std::string error = FitError(std::make_shared<const Dataset>(data), FitOptions{});
  EXPECT_THAT(error, HasSubstr("no truth for p_obs"));
}

TEST(FitObservationModelTest, EmptyBoundsOfAnEstimatedParameterAreNamed) {
  FitOptions options;
  options.bounds["theta_obs"] = {0.5, 0.5};
  EXPECT_THAT(FitError(SimulatedData(2, 50), options), HasSubstr("bounds for theta_obs"));
}

}  // namespace
}  // namespace glimpse
