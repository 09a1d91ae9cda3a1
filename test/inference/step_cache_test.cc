// BuildStepCache (inference/step_cache.h): skipping obstacles beyond the observation
// space's Reach must not change the cache. The same dataset is cached with the cone and
// with the cone behind a wrapper that keeps the default Reach (+inf, nothing skipped):
// every candidate, table entry and constant must be identical.
#include "inference/step_cache.h"

#include <gtest/gtest.h>

#include <memory>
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

}  // namespace
}  // namespace glimpse
