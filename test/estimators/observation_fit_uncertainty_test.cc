// Tests for estimators/observation_fit.h beyond the recovery checked in
// cross_entropy_method_test.cc: the intervals and correlation every fit attaches
// (estimators/uncertainty.h), FitOptions::start (honoured, and its errors), and that
// turning the uncertainty off leaves them empty.
#include "estimators/observation_fit.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "models/agent_model.h"
#include "test/inference/small_paper_dataset.h"

namespace glimpse {
namespace {

using ::testing::HasSubstr;

// The correlation's diagonal: cov(a, a) / sqrt(cov(a, a)^2).
constexpr double kUnitDiagonalTolerance = 1e-12;
// Two evaluations of one log-likelihood that may sum in a different order.
constexpr double kSameValueRelativeTolerance = 1e-9;

const std::vector<double> kTruth = {40.0, 0.45, 0.7};

std::shared_ptr<const Dataset> SmallData() {
  static const auto data = [] {
    return testing::SmallPaperDataset({.r_obs = kTruth[0], .theta_obs = kTruth[1],
                                       .p_obs = kTruth[2], .trajectories = 6,
                                       .max_steps = 1200, .seed = 1});
  }();
  return data;
}

// The exact sweep started near the truth: fast, and exact (the global search is
// tested elsewhere). One thread: a second one only waits on a busy machine.
FitOptions ProfileFit(const std::vector<std::string>& parameters) {
  FitOptions options;
  options.estimator = "profile";
  options.parameters = parameters;
  options.bounds = {{"r_obs", {20.0, 70.0}}, {"theta_obs", {0.25, 1.0}}};
  if (parameters.size() == 3) options.bounds["p_obs"] = {0.3, 1.0};
  options.start = {{"r_obs", 42.0}, {"theta_obs", 0.47}};
  if (parameters.size() == 3) options.start["p_obs"] = 0.6;
  options.likelihood.threads = 1;
  return options;
}

void ExpectIntervalsAndCorrelation(const FitResult& fit) {
  const EstimateResult& e = fit.estimate;
  const size_t n = fit.estimated.size();
  const std::string report = e.summary.FullReport() + e.interval_method;
  ASSERT_EQ(e.intervals.size(), n) << report;
  for (size_t k = 0; k < n; ++k) {
    const int i = static_cast<int>(
        std::find(fit.names.begin(), fit.names.end(), fit.estimated[k]) - fit.names.begin());
    const auto [lo, hi] = e.intervals[k];
    EXPECT_LE(lo, e.params[i]) << fit.estimated[k] << "; " << report;
    EXPECT_GE(hi, e.params[i]) << fit.estimated[k] << "; " << report;
    EXPECT_LT(lo, hi) << fit.estimated[k];
    // A proper interval: far narrower than the search bounds.
    const auto& bounds = ProfileFit(fit.estimated).bounds.at(fit.estimated[k]);
    EXPECT_LT(hi - lo, 0.25 * (bounds.second - bounds.first)) << fit.estimated[k];
    EXPECT_GE(lo, bounds.first);
    EXPECT_LE(hi, bounds.second);
  }
  // Correlation and standard errors for the smooth parameter (p_obs) only: the cone's
  // thresholds have a staircase likelihood, no Hessian (NaN).
  const auto smooth = [&](size_t a) { return fit.estimated[a] == "p_obs"; };
  ASSERT_EQ(e.correlation.size(), n) << report;
  ASSERT_EQ(e.standard_errors.size(), n) << report;
  for (size_t a = 0; a < n; ++a) {
    ASSERT_EQ(e.correlation[a].size(), n);
    for (size_t b = 0; b < n; ++b) {
      if (smooth(a) && smooth(b)) {
        EXPECT_LE(std::abs(e.correlation[a][b]), 1.0 + kUnitDiagonalTolerance) << a << ", " << b;
      } else {
        EXPECT_TRUE(std::isnan(e.correlation[a][b])) << a << ", " << b;
      }
    }
    if (smooth(a)) {
      EXPECT_NEAR(e.correlation[a][a], 1.0, kUnitDiagonalTolerance) << report;
      EXPECT_GT(e.standard_errors[a], 0.0) << report;
      EXPECT_GT(e.sandwich_standard_errors[a], 0.0) << report;
    } else {
      EXPECT_TRUE(std::isnan(e.standard_errors[a])) << fit.estimated[a];
    }
  }
  EXPECT_FALSE(e.interval_method.empty());
  EXPECT_THAT(e.interval_method, HasSubstr("profile likelihood"));
  EXPECT_THAT(e.interval_method, HasSubstr("none for r_obs, theta_obs (a staircase"));
}

TEST(FitUncertaintyTest, TwoThresholdFitHasIntervalsAndNoCorrelation) {
  const FitResult fit = FitObservationModel(SmallData(), PaperAgentModel(),
                                            ProfileFit({"r_obs", "theta_obs"}));
  EXPECT_EQ(fit.estimate.params[2], kTruth[2]);  // fixed at the recorded truth
  // Both are thresholds: intervals, and a correlation that is NaN throughout by design
  // (a staircase has no Hessian), which the helper checks entry by entry.
  ExpectIntervalsAndCorrelation(fit);
}

TEST(FitUncertaintyTest, JointFitHasIntervalsAndCorrelation) {
  const FitResult fit = FitObservationModel(SmallData(), PaperAgentModel(),
                                            ProfileFit({"r_obs", "theta_obs", "p_obs"}));
  ExpectIntervalsAndCorrelation(fit);
  // p_obs: an interval of a smooth parameter, by bisection on the hard likelihood.
  EXPECT_LE(fit.estimate.intervals[2].first, kTruth[2] + 0.1);
  EXPECT_GE(fit.estimate.intervals[2].second, kTruth[2] - 0.1);
}

TEST(FitUncertaintyTest, NoUncertaintyWhenTurnedOff) {
  FitOptions options = ProfileFit({"r_obs", "theta_obs"});
  options.uncertainty = false;
  const FitResult fit = FitObservationModel(SmallData(), PaperAgentModel(), options);
  EXPECT_TRUE(fit.estimate.intervals.empty());
  EXPECT_TRUE(fit.estimate.correlation.empty());
  EXPECT_TRUE(fit.estimate.interval_method.empty());
}

TEST(FitUncertaintyTest, TheStartIsHonoured) {
  // The estimator's initial value is the likelihood at the given start (the search
  // box with p_obs fixed at the truth).
  FitOptions options = ProfileFit({"r_obs", "theta_obs"});
  options.uncertainty = false;
  const FitResult fit = FitObservationModel(SmallData(), PaperAgentModel(), options);
  const TrajectoryLikelihood engine(SmallData(), PaperAgentModel(), {20.0, 0.25, kTruth[2]},
                                    {70.0, 1.0, kTruth[2]}, options.likelihood);
  const double at_start = engine.Evaluate(std::vector<double>{42.0, 0.47, kTruth[2]}).log_likelihood;
  EXPECT_NEAR(fit.estimate.summary.initial_value, at_start,
              kSameValueRelativeTolerance * std::abs(at_start));
  // Without a start, the middle of the bounds.
  options.start.clear();
  const FitResult middle = FitObservationModel(SmallData(), PaperAgentModel(), options);
  const double at_middle = engine.Evaluate(std::vector<double>{45.0, 0.625, kTruth[2]}).log_likelihood;
  EXPECT_NEAR(middle.estimate.summary.initial_value, at_middle,
              kSameValueRelativeTolerance * std::abs(at_middle));
}

std::string FitError(const FitOptions& options) {
  try {
    FitObservationModel(SmallData(), PaperAgentModel(), options);
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(FitUncertaintyTest, StartOutsideItsBoundsIsNamed) {
  FitOptions options = ProfileFit({"r_obs", "theta_obs"});
  options.start["r_obs"] = 80.0;
  std::string error = FitError(options);
  EXPECT_THAT(error, HasSubstr("start r_obs = 80"));
  EXPECT_THAT(error, HasSubstr("outside its bounds [20, 70]"));
  options = ProfileFit({"r_obs", "theta_obs"});
  options.start["theta_obs"] = 0.1;
  EXPECT_THAT(FitError(options), HasSubstr("start theta_obs = 0.1"));
  // Against the model's default bounds when none are given.
  options = ProfileFit({"r_obs", "theta_obs"});
  options.bounds.clear();
  options.start["r_obs"] = 130.0;
  EXPECT_THAT(FitError(options), HasSubstr("start r_obs = 130"));
  options.start["r_obs"] = std::nan("");
  EXPECT_THAT(FitError(options), HasSubstr("start r_obs"));
}

TEST(FitUncertaintyTest, StartForAParameterNotEstimatedIsNamed) {
  FitOptions options = ProfileFit({"r_obs", "theta_obs"});
  options.start["p_obs"] = 0.5;
  std::string error = FitError(options);
  EXPECT_THAT(error, HasSubstr("'p_obs'"));
  EXPECT_THAT(error, HasSubstr("not being estimated"));
  options = ProfileFit({"r_obs", "theta_obs"});
  options.start["range"] = 50.0;  // not a parameter at all
  EXPECT_THAT(FitError(options), HasSubstr("'range'"));
}

}  // namespace
}  // namespace glimpse
