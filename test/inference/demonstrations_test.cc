// Tests for inference/demonstrations.h: sample counts, displacements by hand, and that
// the policy's observations hold exactly the obstacles the demonstrator noticed.
#include "inference/demonstrations.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <set>

#include "inference/simulator.h"
#include "models/agent_model.h"
#include "test/inference/small_paper_dataset.h"

namespace glimpse {
namespace {

// A hand-made trajectory: moving along +x at 1 per step, psi == phi == 0.
Dataset StraightLine(int steps, std::vector<Obstacle> obstacles) {
  Dataset d;
  d.info.truth = {{"r_obs", 30.0}, {"theta_obs", 0.5}, {"p_obs", 1.0}};
  d.info.seed = 3;
  Trajectory t;
  t.world.start.position = Vec2(0, 0);
  t.world.goal = Vec2(1000, 0);
  t.world.obstacles = std::move(obstacles);
  for (int k = 0; k <= steps; ++k) {
    AgentState x;
    x.position = Vec2(k, 0);
    t.states.push_back(x);
  }
  d.trajectories.push_back(t);
  return d;
}

TEST(DemonstrationsTest, DisplacementsByHandClampedAtTheEnd) {
  const Dataset d = StraightLine(10, {});
  DemonstrationOptions o;
  o.action_stride = 3;
  o.horizon = 4;
  o.observation.max_obstacles = 0;
  const std::vector<uint32_t> ids = {0};
  const Demonstrations demos = BuildDemonstrations(d, PaperAgentModel(), o, ids);
  ASSERT_EQ(demos.size(), 10u);  // one sample per recorded action
  // Sample t = 5: displacements over [5,8], [8,10 (clamped)], then standing still.
  const float* a = demos.actions.data() + 5 * 4 * 3;
  EXPECT_FLOAT_EQ(a[0], 3.0f);
  EXPECT_FLOAT_EQ(a[3], 2.0f);
  EXPECT_FLOAT_EQ(a[6], 0.0f);
  EXPECT_FLOAT_EQ(a[1], 0.0f);
  EXPECT_FLOAT_EQ(a[2], 0.0f);
  // Its first observation frame is step 5 - 3 = 2: position x = 2 / 640.
  const float* c = demos.conditions.data() + 5 * demos.cond_dim;
  EXPECT_FLOAT_EQ(c[0], 2.0f / 640.0f);
  EXPECT_FLOAT_EQ(c[demos.cond_dim / 2], 5.0f / 640.0f);
  o.frame_step = 4;
  EXPECT_EQ(BuildDemonstrations(d, PaperAgentModel(), o, ids).size(), 3u);  // t = 0, 4, 8
}

// The straight line turned to run along +y: in the agent frame its actions are forward
// (3, 0), whatever the world direction; the goal is ahead.
TEST(DemonstrationsTest, AgentFrameActionsAreForward) {
  Dataset d = StraightLine(10, {});
  for (AgentState& x : d.trajectories[0].states) {
    x.position = Vec2(7, x.position.x());
    x.phi = x.psi = kPi / 2;
  }
  d.trajectories[0].world.goal = Vec2(7, 1000);
  DemonstrationOptions o;
  o.action_stride = 3;
  o.horizon = 2;
  o.observation.max_obstacles = 0;
  o.observation.frame = PolicyFrame::kAgent;
  const std::vector<uint32_t> ids = {0};
  const Demonstrations demos = BuildDemonstrations(d, PaperAgentModel(), o, ids);
  const float* a = demos.actions.data();  // sample t = 0
  EXPECT_NEAR(a[0], 3.0f, 1e-5);
  EXPECT_NEAR(a[1], 0.0f, 1e-5);
  EXPECT_NEAR(a[3], 3.0f, 1e-5);
  EXPECT_NEAR(a[4], 0.0f, 1e-5);
  // Sample t = 5, newest frame: at the origin, goal 995 ahead; oldest frame 3 behind.
  const float* c = demos.conditions.data() + 5 * demos.cond_dim;
  const int f = demos.cond_dim / 2;
  EXPECT_NEAR(c[0], -3.0f / 640.0f, 1e-6);
  EXPECT_NEAR(c[f], 0.0f, 1e-6);
  EXPECT_NEAR(c[f + 6], 995.0f / 640.0f, 1e-5);
  EXPECT_NEAR(c[f + 7], 0.0f, 1e-5);
}

TEST(DemonstrationsTest, ObservationsHoldOnlyWhatTheConeNoticed) {
  // Ahead within range (seen), behind (never seen), far ahead (seen once near).
  const Dataset d = StraightLine(40, {Obstacle::Static({20, 0}, 2.5), Obstacle::Static({-15, 0}, 2.5),
                                      Obstacle::Static({80, 0}, 2.5)});
  DemonstrationOptions o;
  o.observation.max_obstacles = 3;
  o.observation.observation_steps = 1;
  const std::vector<uint32_t> ids = {0};
  const Demonstrations demos = BuildDemonstrations(d, PaperAgentModel(), o, ids);
  for (size_t s = 0; s < demos.size(); ++s) {
    const float* c = demos.conditions.data() + s * demos.cond_dim;
    const double x = s;  // the agent's position at step s
    std::multiset<long> seen;
    for (int k = 0; k < 3; ++k)
      if (c[8 + 4 * k + 3] == 1.0f) seen.insert(std::lround(c[8 + 4 * k] * 100.0 + x));
    std::multiset<long> expected;
    for (double ox : {20.0, -15.0, 80.0}) {
      const double ahead = ox - x;  // a disc of radius 2.5 on the axis is inside iff it reaches the apex or
      // its near edge is within the range 30
      if (ahead > -2.5 && ahead < 32.5) expected.insert(std::lround(ox));
    }
    EXPECT_EQ(seen, expected) << "step " << s;
  }
}

TEST(DemonstrationsTest, SimulatedDatasetReproducesTheSimulatorsDetections) {
  const Dataset d = testing::SimulateSmallPaperDataset(
      {.r_obs = 60.0, .theta_obs = 0.6, .p_obs = 0.5, .trajectories = 2, .max_steps = 300, .seed = 11});
  DemonstrationOptions o;
  o.observation.observation_steps = 1;
  o.observation.max_obstacles = 30;
  const std::vector<uint32_t> ids = {1};
  const Demonstrations demos = BuildDemonstrations(d, PaperAgentModel(), o, ids);
  const auto detection = PaperAgentModel().observation->Bind(std::vector<double>{60.0, 0.6, 0.5});
  const RandomStream draws(11, RandomStream::Purpose::kDetection);
  std::vector<DetectedObstacle> noticed;
  const AgentModel model = PaperAgentModel();
  size_t total = 0, with_detections = 0;
  for (size_t t = 0; t < demos.size(); ++t) {
    NoticeObstacles(d.trajectories[1].world, *detection, draws, 1, static_cast<int>(t), t * 1.0,
                    d.trajectories[1].states[t], noticed);
    int mask = 0;
    for (int k = 0; k < 30; ++k) mask += demos.conditions[t * demos.cond_dim + 8 + 4 * k + 3] > 0;
    EXPECT_EQ(mask, static_cast<int>(noticed.size())) << t;
    total += noticed.size();
    // The truth these draws must match is the recorded motion, not NoticeObstacles
    // itself: the noise-free reference, acting on what was re-drawn, moves to the next
    // recorded state (a different set of detections would, as a rule, not).
    if (t + 1 < d.trajectories[1].states.size()) {
      const AgentState& x = d.trajectories[1].states[t];
      const PolicyContext context{d.trajectories[1].world.goal, t * d.info.h};
      const AgentState next = model.dynamics->Step(
          x, model.policy->Act(x, context, noticed), d.info.h);
      EXPECT_NEAR(next.position.x(), d.trajectories[1].states[t + 1].position.x(), 1e-9) << t;
      EXPECT_NEAR(next.position.y(), d.trajectories[1].states[t + 1].position.y(), 1e-9) << t;
      EXPECT_NEAR(next.phi, d.trajectories[1].states[t + 1].phi, 1e-9) << t;
      if (!noticed.empty()) ++with_detections;
    }
  }
  EXPECT_GT(total, 0u);  // the check saw some detections
  EXPECT_GT(with_detections, 10u);
}

// Relabelling with the noise-free agent: on noise-free data it changes nothing, even
// with random detections (the same draws) and trajectories cut at the step limit.
TEST(DemonstrationsTest, ExpertLabelsOfNoiseFreeDataAreTheRecordedOnes) {
  const Dataset d = testing::SimulateSmallPaperDataset(
      {.r_obs = 60.0, .theta_obs = 0.6, .p_obs = 0.5, .trajectories = 2, .max_steps = 300, .seed = 11});
  ASSERT_EQ(d.trajectories[0].states.size(), 301u);  // cut at the limit
  DemonstrationOptions o;
  o.action_stride = 4;
  const std::vector<uint32_t> ids = {0, 1};
  const Demonstrations recorded = BuildDemonstrations(d, PaperAgentModel(), o, ids);
  o.expert_labels = true;
  const Demonstrations expert = BuildDemonstrations(d, PaperAgentModel(), o, ids);
  EXPECT_EQ(expert.actions, recorded.actions);
  EXPECT_EQ(expert.conditions, recorded.conditions);
}

// On data generated with action noise the labels are the noise-free agent's moves: from
// the start, exactly those of the noise-free dataset with the same seed (same layouts,
// same detection draws), which the noisy record itself is not.
TEST(DemonstrationsTest, ExpertLabelsOfNoisyDataAreTheNoiseFreeAgentsMoves) {
  testing::SmallPaperDatasetSpec spec{
      .r_obs = 60.0, .theta_obs = 0.6, .p_obs = 0.5, .trajectories = 1, .max_steps = 400, .seed = 5};
  const Dataset clean = testing::SimulateSmallPaperDataset(spec);
  spec.noise.sigma = {0.05, 0.01, 0.0};
  const Dataset noisy = testing::SimulateSmallPaperDataset(spec);
  DemonstrationOptions o;
  o.frame_step = 50;
  const std::vector<uint32_t> ids = {0};
  const Demonstrations truth = BuildDemonstrations(clean, PaperAgentModel(), o, ids);
  const Demonstrations recorded = BuildDemonstrations(noisy, PaperAgentModel(), o, ids);
  o.expert_labels = true;
  const Demonstrations expert = BuildDemonstrations(noisy, PaperAgentModel(), o, ids);
  ASSERT_EQ(expert.size(), recorded.size());
  EXPECT_EQ(expert.conditions, recorded.conditions);  // only the labels change
  const size_t n = static_cast<size_t>(o.horizon) * Demonstrations::kActionDim;
  const std::vector<float> first(expert.actions.begin(), expert.actions.begin() + n);
  EXPECT_EQ(first, std::vector<float>(truth.actions.begin(), truth.actions.begin() + n));
  EXPECT_NE(first, std::vector<float>(recorded.actions.begin(), recorded.actions.begin() + n));
  // Later samples start from states the noise reached; their labels are still moves of
  // at most vmax h = 0.5 a step, and not the recorded ones.
  EXPECT_NE(expert.actions, recorded.actions);
  for (size_t i = 0; i < expert.actions.size(); i += 3)
    EXPECT_LE(std::hypot(expert.actions[i], expert.actions[i + 1]), 0.5f * o.action_stride + 1e-5f);
}

TEST(DemonstrationsTest, ExpertLabelsRefuseDataOfAnotherPolicy) {
  Dataset d = testing::SimulateSmallPaperDataset(
      {.r_obs = 60.0, .theta_obs = 0.6, .p_obs = 1.0, .trajectories = 1, .max_steps = 50, .seed = 2});
  d.info.policy = "diffusion";
  DemonstrationOptions o;
  o.expert_labels = true;
  const std::vector<uint32_t> ids = {0};
  EXPECT_THROW(BuildDemonstrations(d, PaperAgentModel(), o, ids), std::invalid_argument);
  o.expert_labels = false;
  EXPECT_NO_THROW(BuildDemonstrations(d, PaperAgentModel(), o, ids));
}

TEST(DemonstrationsTest, SplitIsByTrajectorySeededAndComplete) {
  std::vector<uint32_t> a, b, c, d;
  SplitTrajectories(100, 0.1, 5, a, b);
  EXPECT_EQ(a.size(), 90u);
  EXPECT_EQ(b.size(), 10u);
  std::vector<uint32_t> all = a;
  all.insert(all.end(), b.begin(), b.end());
  std::sort(all.begin(), all.end());
  for (uint32_t i = 0; i < 100; ++i) EXPECT_EQ(all[i], i);
  SplitTrajectories(100, 0.1, 5, c, d);
  EXPECT_EQ(b, d);
  SplitTrajectories(100, 0.1, 6, c, d);
  EXPECT_NE(b, d);
  SplitTrajectories(2, 0.01, 1, c, d);
  EXPECT_EQ(d.size(), 1u);  // at least one held out
  SplitTrajectories(1, 0.5, 1, c, d);
  EXPECT_EQ(c.size(), 1u);  // a single trajectory is never all held out
  EXPECT_TRUE(d.empty());
  EXPECT_THROW(SplitTrajectories(10, 1.0, 1, c, d), std::invalid_argument);
}

TEST(DemonstrationsTest, GoalReachingKeepsOnlyTrajectoriesThatEndAtTheGoal) {
  Dataset d = StraightLine(10, {});  // ends at x = 10, goal at 1000: not reached
  d.trajectories.push_back(d.trajectories[0]);
  d.trajectories[1].world.goal = Vec2(12, 0);  // within the tolerance of 15
  d.trajectories.push_back(d.trajectories[1]);
  d.trajectories[2].states.clear();
  const std::vector<uint32_t> ids = {2, 1, 0};
  EXPECT_EQ(GoalReachingTrajectories(d, ids), std::vector<uint32_t>{1});
  const std::vector<uint32_t> missing = {3};
  EXPECT_THROW(GoalReachingTrajectories(d, missing), std::invalid_argument);
}

TEST(DemonstrationsTest, EmptyDatasetIsRefused) {
  Dataset d = StraightLine(0, {});
  const std::vector<uint32_t> ids = {0};
  EXPECT_THROW(BuildDemonstrations(d, PaperAgentModel(), {}, ids), std::invalid_argument);
}

}  // namespace
}  // namespace glimpse
