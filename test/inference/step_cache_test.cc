// BuildStepCache (inference/step_cache.h): skipping obstacles beyond the observation
// space's Reach must not change the cache. The same dataset is cached with the cone and
// with the cone behind a wrapper that keeps the default Reach (+inf, nothing skipped):
// every candidate, table entry and constant must be identical. A step with more
// candidates than its 64-bit detection masks hold is refused, named.
#include "inference/step_cache.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "models/cone_observation_space.h"
#include "test/inference/small_paper_dataset.h"

namespace glimpse {
namespace {

// The cone, with every method forwarded except Reach.
class ConeWithoutReach final : public ObservationSpace {
 public:
  std::vector<ParameterSpec> parameters() const override { return cone_.parameters(); }
  bool MayIntersect(const SensedObstacle& o, std::span<const double> lower,
                    std::span<const double> upper) const override {
    return cone_.MayIntersect(o, lower, upper);
  }
  std::unique_ptr<Membership> Bind(std::span<const double> params) const override {
    return cone_.Bind(params);
  }
  std::string name() const override { return "cone without reach"; }

 private:
  ConeObservationSpace cone_;
};

TEST(StepCacheTest, SkippingObstaclesBeyondTheReachChangesNothing) {
  const AgentModel model = PaperAgentModel();
  const Dataset data = testing::SimulateSmallPaperDataset(
      {.r_obs = 60.0, .theta_obs = 0.6, .p_obs = 0.7, .trajectories = 6, .max_steps = 800, .seed = 5});
  AgentModel unbounded = model;
  unbounded.observation =
      std::make_shared<ObservationModel>(std::make_shared<ConeWithoutReach>());
  ASSERT_EQ(unbounded.observation->Reach(std::vector<double>{80.0, 0.9, 1.0}),
            std::numeric_limits<double>::infinity());

  // Boxes whose widest range reaches a few obstacles only, and most of the world.
  for (const double r_max : {25.0, 80.0, 300.0}) {
    const std::vector<double> lower = {10.0, 0.1, 0.7}, upper = {r_max, 1.2, 0.7};
    const ActionNoise noise = DefaultScoringNoise();
    const internal::StepCache a =
        internal::BuildStepCache(data, model, noise, lower, upper, {});
    const internal::StepCache b =
        internal::BuildStepCache(data, unbounded, noise, lower, upper, {});
    ASSERT_GT(a.candidates.size(), 0u) << "r_max " << r_max;
    ASSERT_EQ(a.steps.size(), b.steps.size()) << "r_max " << r_max;
    ASSERT_EQ(a.candidate_ids, b.candidate_ids) << "r_max " << r_max;
    ASSERT_EQ(a.log_policy, b.log_policy) << "r_max " << r_max;
    ASSERT_EQ(a.relevant, b.relevant) << "r_max " << r_max;
    EXPECT_EQ(a.constant, b.constant) << "r_max " << r_max;
    EXPECT_EQ(a.trajectory_begin, b.trajectory_begin) << "r_max " << r_max;
    for (size_t k = 0; k < a.candidates.size(); ++k) {
      ASSERT_EQ(a.candidates[k].x, b.candidates[k].x);
      ASSERT_EQ(a.candidates[k].y, b.candidates[k].y);
    }
  }
}

// Two trajectories of the paper's scenario, the second cut to a few states with
// `obstacles` discs of radius 0.5 on an arc 30 ahead of its first sensor heading,
// within +-0.2 rad of it: every one is a candidate of the box below at step 0.
Dataset Crowded(int obstacles) {
  Dataset data = testing::SimulateSmallPaperDataset(
      {.r_obs = 40.0, .theta_obs = 0.5, .p_obs = 0.7, .trajectories = 2, .max_steps = 60, .seed = 3});
  Trajectory& t = data.trajectories[1];
  t.states.resize(4);
  const AgentState& x = t.states[0];
  t.world.obstacles.clear();
  for (int k = 0; k < obstacles; ++k) {
    const double angle = x.psi - 0.2 + 0.4 * k / std::max(obstacles - 1, 1);
    t.world.obstacles.push_back(Obstacle::Static(
        x.position + 30.0 * Vec2(std::cos(angle), std::sin(angle)), 0.5));
  }
  return data;
}

TEST(StepCacheTest, MoreCandidatesThanTheMasksHoldAreRefusedAndNamed) {
  const std::vector<double> lower = {20.0, 0.25, 0.3}, upper = {70.0, 1.0, 1.0};
  internal::StepCacheOptions options;
  options.threads = 1;
  // 64 fit: the step is cached (live, beyond K) with all of them.
  const internal::StepCache fits = internal::BuildStepCache(
      Crowded(64), PaperAgentModel(), DefaultScoringNoise(), lower, upper, options);
  EXPECT_EQ(fits.max_candidates, 64);
  try {
    internal::BuildStepCache(Crowded(70), PaperAgentModel(), DefaultScoringNoise(), lower, upper,
                             options);
    FAIL() << "a step with 70 candidates was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_THAT(std::string(e.what()), ::testing::HasSubstr("trajectory 1 step 0: 70 candidate"));
    EXPECT_THAT(std::string(e.what()), ::testing::HasSubstr("64"));
  }
}

}  // namespace
}  // namespace glimpse
