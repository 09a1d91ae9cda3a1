// Tests for inference/smoothed_likelihood.h: the exact gradient against central
// finite differences of the value, per-trajectory scores against the total, the
// limit as the temperature goes to 0, determinism, and the constructor's errors.
#include "inference/smoothed_likelihood.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "models/agent_model.h"
#include "test/inference/small_paper_dataset.h"

namespace glimpse {
namespace {

using ::testing::HasSubstr;

// Central-difference steps per parameter (r_obs, theta_obs, p_obs): far below the
// smoothing scales (100 t world units, t rad) of the temperatures tested.
const std::vector<double> kSteps = {1e-4, 1e-6, 1e-6};
// Gradient vs central differences: relative to max(|difference|, 1).
constexpr double kGradientRelativeTolerance = 1e-5;
// Per-trajectory scores vs the gradient: the same sums in the same order.
constexpr double kScoreRelativeTolerance = 1e-12;
// Over the temperatures below, the gap to the hard value shrinks at least this much.
constexpr double kRequiredShrink = 0.1;

const std::vector<double> kTruth = {40.0, 0.5, 0.7};
const std::vector<double> kLower = {20.0, 0.25, 0.3};
const std::vector<double> kUpper = {70.0, 1.0, 1.0};
// Points of the box at which the tests look, the truth among them.
const std::vector<std::vector<double>> kPoints = {kTruth, {45.0, 0.6, 0.5}, {50.0, 0.4, 0.6}};

std::shared_ptr<const Dataset> SmallData() {
  static const auto data = [] {
    return testing::SmallPaperDataset({.r_obs = 40.0, .theta_obs = 0.5, .p_obs = 0.7,
                                       .trajectories = 4, .max_steps = 500, .seed = 31});
  }();
  return data;
}

// One thread: the dataset is tiny, and a second thread only waits on a busy machine.
LikelihoodOptions Options(int threads = 1) {
  LikelihoodOptions options;
  options.threads = threads;
  return options;
}

TrajectoryLikelihood MakeEngine(const LikelihoodOptions& options = Options()) {
  return TrajectoryLikelihood(SmallData(), PaperAgentModel(), kLower, kUpper, options);
}

TEST(SmoothedLikelihoodTest, GradientMatchesCentralDifferences) {
  const auto engine = MakeEngine();
  const SmoothedLikelihood smooth(engine);
  for (double t : {0.01, 0.002}) {
    for (const auto& p : kPoints) {
      const SmoothedValue v = smooth.Evaluate(p, t);
      ASSERT_EQ(v.gradient.size(), 3u);
      ASSERT_TRUE(std::isfinite(v.value));
      EXPECT_TRUE(v.per_trajectory.empty());  // not asked for
      for (int k = 0; k < 3; ++k) {
        std::vector<double> plus = p, minus = p;
        plus[k] += kSteps[k];
        minus[k] -= kSteps[k];
        const double fd =
            (smooth.Evaluate(plus, t).value - smooth.Evaluate(minus, t).value) / (2.0 * kSteps[k]);
        EXPECT_NEAR(v.gradient[k], fd, kGradientRelativeTolerance * std::max(std::abs(fd), 1.0))
            << "parameter " << k << " at (" << p[0] << ", " << p[1] << ", " << p[2]
            << "), temperature " << t;
      }
    }
  }
}

TEST(SmoothedLikelihoodTest, PerTrajectoryScoresSumToTheGradient) {
  const auto engine = MakeEngine();
  const SmoothedLikelihood smooth(engine);
  for (const auto& p : kPoints) {
    const SmoothedValue total = smooth.Evaluate(p, 0.005);
    const SmoothedValue scores = smooth.Evaluate(p, 0.005, /*per_trajectory=*/true);
    // Asking for the scores changes nothing else.
    EXPECT_EQ(scores.value, total.value);
    EXPECT_EQ(scores.gradient, total.gradient);
    ASSERT_EQ(scores.per_trajectory.size(), SmallData()->trajectories.size());
    std::vector<double> sum(3, 0.0);
    for (const auto& g : scores.per_trajectory) {
      ASSERT_EQ(g.size(), 3u);
      for (int k = 0; k < 3; ++k) sum[k] += g[k];
    }
    for (int k = 0; k < 3; ++k)
      EXPECT_NEAR(sum[k], total.gradient[k], kScoreRelativeTolerance * std::abs(total.gradient[k]))
          << "parameter " << k;
  }
}

TEST(SmoothedLikelihoodTest, ApproachesTheHardLikelihoodAsTheTemperatureFalls) {
  const auto engine = MakeEngine();
  const SmoothedLikelihood smooth(engine);
  const std::vector<double> temperatures = {0.01, 0.003, 0.001, 3e-4, 1e-4};
  for (const auto& p : kPoints) {
    const double hard = engine.Evaluate(p).log_likelihood;
    double first_gap = 0.0, last_gap = std::numeric_limits<double>::infinity();
    for (double t : temperatures) {
      const double gap = std::abs(smooth.Evaluate(p, t).value - hard);
      EXPECT_LT(gap, last_gap) << "temperature " << t << " at (" << p[0] << ", " << p[1] << ", "
                               << p[2] << ")";
      if (t == temperatures.front()) first_gap = gap;
      last_gap = gap;
    }
    EXPECT_LT(last_gap, kRequiredShrink * first_gap)
        << "at (" << p[0] << ", " << p[1] << ", " << p[2] << ")";
  }
}

TEST(SmoothedLikelihoodTest, IsBitIdenticalOnOneAndTwoThreads) {
  const auto one = MakeEngine(Options(1)), two = MakeEngine(Options(2));
  const SmoothedLikelihood a(one), b(two);
  for (const auto& p : kPoints) {
    const SmoothedValue va = a.Evaluate(p, 0.003, true), vb = b.Evaluate(p, 0.003, true);
    EXPECT_EQ(va.value, vb.value);
    EXPECT_EQ(va.gradient, vb.gradient);
    EXPECT_EQ(va.per_trajectory, vb.per_trajectory);
  }
}

TEST(SmoothedLikelihoodTest, RefusesLiveSteps) {
  LikelihoodOptions options = Options();
  options.max_exact_candidates = 2;
  const auto engine = MakeEngine(options);
  ASSERT_GT(engine.cache().live_steps, 0u);
  try {
    const SmoothedLikelihood smooth(engine);
    FAIL() << "an engine with live steps was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_THAT(std::string(e.what()), HasSubstr("max_exact_candidates"));
  }
}

}  // namespace
}  // namespace glimpse
