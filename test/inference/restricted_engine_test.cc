// TrajectoryLikelihood::Restricted (inference/step_cache.h, RestrictStepCache) to
// rounding: trajectory_likelihood_test.cc checks agreement to 1e-9 for one
// restriction; here the restricted engine must agree with the full one to 1e-12
// relative, term for term, also after restricting a restricted engine again, and with
// the step bookkeeping preserved.
#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <random>
#include <vector>

#include "inference/trajectory_likelihood.h"
#include "models/agent_model.h"
#include "test/inference/small_paper_dataset.h"

namespace glimpse {
namespace {

// The restricted engine sums the same terms; only the constant's order differs.
constexpr double kRelativeTolerance = 1e-12;
constexpr int kTrials = 25;

const std::vector<double> kLower = {20.0, 0.25, 0.3};
const std::vector<double> kUpper = {70.0, 1.0, 1.0};
const std::vector<double> kMiddleLower = {30.0, 0.35, 0.5}, kMiddleUpper = {55.0, 0.7, 0.9};
const std::vector<double> kInnerLower = {36.0, 0.42, 0.6}, kInnerUpper = {44.0, 0.55, 0.8};

std::shared_ptr<const Dataset> Data(bool noisy) {
  ActionNoise noise;
  if (noisy) noise.sigma = {0.02, 0.002, 0.0};
  return testing::SmallPaperDataset({.r_obs = 40.0, .theta_obs = 0.5, .p_obs = 0.7,
                                     .trajectories = 4, .max_steps = 500,
                                     .seed = noisy ? 42u : 41u, .noise = noise});
}

TrajectoryLikelihood MakeEngine(std::shared_ptr<const Dataset> data) {
  LikelihoodOptions options;
  options.threads = 1;
  return TrajectoryLikelihood(std::move(data), PaperAgentModel(), kLower, kUpper, options);
}

std::vector<double> RandomPoint(std::mt19937_64& rng, const std::vector<double>& lower,
                                const std::vector<double>& upper) {
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::vector<double> p(lower.size());
  for (size_t k = 0; k < p.size(); ++k) p[k] = lower[k] + (upper[k] - lower[k]) * unit(rng);
  return p;
}

void ExpectAgrees(const TrajectoryLikelihood& full, const TrajectoryLikelihood& restricted,
                  const std::vector<double>& params) {
  const LikelihoodResult a = full.Evaluate(params), b = restricted.Evaluate(params);
  const auto where = [&] {
    return ::testing::Message() << "at (" << params[0] << ", " << params[1] << ", " << params[2]
                                << ")";
  };
  EXPECT_NEAR(b.log_likelihood, a.log_likelihood, kRelativeTolerance * std::abs(a.log_likelihood))
      << where();
  ASSERT_EQ(b.per_trajectory.size(), a.per_trajectory.size());
  for (size_t i = 0; i < a.per_trajectory.size(); ++i)
    EXPECT_NEAR(b.per_trajectory[i], a.per_trajectory[i],
                kRelativeTolerance * std::abs(a.per_trajectory[i]))
        << "trajectory " << i << " " << where();
  EXPECT_EQ(b.standard_error, 0.0);
  EXPECT_EQ(b.monte_carlo_steps, 0u);
  EXPECT_EQ(b.non_finite_steps, a.non_finite_steps);
  // Steps only move from "with candidates" to "constant".
  EXPECT_EQ(b.exact_steps + b.constant_steps, a.exact_steps + a.constant_steps) << where();
  EXPECT_LE(b.exact_steps, a.exact_steps) << where();
}

void ExpectRestrictionsAgree(std::shared_ptr<const Dataset> data, uint64_t seed) {
  const auto full = MakeEngine(std::move(data));
  const auto middle = full.Restricted(kMiddleLower, kMiddleUpper);
  const auto inner = middle.Restricted(kInnerLower, kInnerUpper);  // restricted twice
  const auto direct = full.Restricted(kInnerLower, kInnerUpper);
  EXPECT_EQ(inner.lower(), kInnerLower);
  EXPECT_EQ(inner.upper(), kInnerUpper);
  // Each restriction drops candidates, and restricting twice keeps what restricting
  // once to the same box does.
  EXPECT_LT(middle.cache().candidates.size(), full.cache().candidates.size());
  EXPECT_LT(inner.cache().candidates.size(), middle.cache().candidates.size());
  EXPECT_EQ(inner.cache().candidates.size(), direct.cache().candidates.size());
  EXPECT_EQ(inner.cache().steps.size(), direct.cache().steps.size());
  EXPECT_EQ(inner.cache().candidate_ids, direct.cache().candidate_ids);
  EXPECT_EQ(inner.cache().log_policy, direct.cache().log_policy);

  std::mt19937_64 rng(seed);
  for (int trial = 0; trial < kTrials; ++trial) {
    std::vector<double> p = RandomPoint(rng, kMiddleLower, kMiddleUpper);
    if (trial == 0) p = kMiddleLower;
    if (trial == 1) p = kMiddleUpper;
    ExpectAgrees(full, middle, p);
    std::vector<double> q = RandomPoint(rng, kInnerLower, kInnerUpper);
    if (trial == 0) q = kInnerLower;
    if (trial == 1) q = kInnerUpper;
    ExpectAgrees(full, inner, q);
    ExpectAgrees(full, direct, q);
    ExpectAgrees(middle, inner, q);
  }
}

TEST(RestrictedEngineTest, AgreesToRoundingOnNoiseFreeData) { ExpectRestrictionsAgree(Data(false), 7); }

TEST(RestrictedEngineTest, AgreesToRoundingOnNoisyData) { ExpectRestrictionsAgree(Data(true), 8); }

TEST(RestrictedEngineTest, RestrictingToTheSameBoxChangesNothing) {
  const auto full = MakeEngine(Data(false));
  const auto same = full.Restricted(kLower, kUpper);
  EXPECT_EQ(same.cache().candidates.size(), full.cache().candidates.size());
  std::mt19937_64 rng(9);
  for (int trial = 0; trial < kTrials; ++trial) ExpectAgrees(full, same, RandomPoint(rng, kLower, kUpper));
}

TEST(RestrictedEngineTest, PointBoxOfAFixedParameter) {
  // A fixed parameter is a point box (lower == upper), as FitObservationModel builds.
  const auto full = MakeEngine(Data(true));
  const std::vector<double> lower = {30.0, 0.4, 0.7}, upper = {50.0, 0.6, 0.7};
  const auto restricted = full.Restricted(lower, upper);
  std::mt19937_64 rng(10);
  for (int trial = 0; trial < kTrials; ++trial) ExpectAgrees(full, restricted, RandomPoint(rng, lower, upper));
}

TEST(RestrictedEngineTest, ForcedMonteCarloKeepsTheStepsOfFixedProbability) {
  // With p_obs fixed, a candidate inside every cone of the box has one probability:
  // without Monte Carlo its step's exact term is a constant, but the full engine under
  // force_monte_carlo draws it at every evaluation, and the restricted one must too.
  LikelihoodOptions options;
  options.threads = 1;
  options.force_monte_carlo = true;
  options.monte_carlo_draws = 64;
  options.seed = 3;
  const auto data = Data(true);
  const TrajectoryLikelihood full(data, PaperAgentModel(), kLower, kUpper, options);
  const std::vector<double> lower = {36.0, 0.42, 0.7}, upper = {44.0, 0.55, 0.7};
  const auto restricted = full.Restricted(lower, upper);
  // Some step is folded into the constant without Monte Carlo: fewer steps remain than
  // where p_obs is free (then no probability is fixed).
  const auto exact = MakeEngine(data);
  ASSERT_LT(exact.Restricted(lower, upper).cache().steps.size(),
            exact.Restricted({36.0, 0.42, 0.6}, {44.0, 0.55, 0.8}).cache().steps.size());
  std::mt19937_64 rng(11);
  for (int trial = 0; trial < kTrials; ++trial) {
    const std::vector<double> p = trial == 0 ? lower : RandomPoint(rng, lower, upper);
    const LikelihoodResult a = full.Evaluate(p), b = restricted.Evaluate(p);
    ASSERT_GT(a.monte_carlo_steps, 0u);
    EXPECT_NEAR(b.log_likelihood, a.log_likelihood,
                kRelativeTolerance * std::abs(a.log_likelihood)) << "trial " << trial;
    EXPECT_NEAR(b.standard_error, a.standard_error, kRelativeTolerance * a.standard_error)
        << "trial " << trial;
    EXPECT_EQ(b.monte_carlo_steps, a.monte_carlo_steps) << "trial " << trial;
    // Steps with nothing detectable in the box still move to the constant.
    EXPECT_EQ(b.exact_steps + b.constant_steps, a.exact_steps + a.constant_steps);
    EXPECT_EQ(b.non_finite_steps, a.non_finite_steps);
  }
}

}  // namespace
}  // namespace glimpse
