// Tests for inference/simulator.h: determinism across thread counts and seeds, the
// stopping rule, and the noise-free behaviour without detections.
#include "inference/simulator.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>
#include <string>

#include "models/agent_model.h"
#include "models/scenario.h"
#include "models/unicycle.h"

namespace glimpse {
namespace {

using ::testing::HasSubstr;

Scenario SmallScenario(int trajectories = 10, int max_steps = 600) {
  Scenario s = PaperScenario(55.0, 0.392, 0.75);
  s.trajectories = trajectories;
  s.max_steps = max_steps;
  return s;
}

Dataset Simulate(const Scenario& scenario, uint64_t seed, int threads) {
  SimulationOptions options;
  options.seed = seed;
  options.threads = threads;
  return SimulateScenario(scenario, PaperAgentModel(), options);
}

bool SameStates(const Dataset& a, const Dataset& b) {
  if (a.trajectories.size() != b.trajectories.size()) return false;
  for (size_t t = 0; t < a.trajectories.size(); ++t) {
    const auto &sa = a.trajectories[t].states, &sb = b.trajectories[t].states;
    if (sa.size() != sb.size()) return false;
    for (size_t k = 0; k < sa.size(); ++k)
      if (sa[k].position != sb[k].position || sa[k].phi != sb[k].phi || sa[k].psi != sb[k].psi)
        return false;
  }
  return true;
}

TEST(SimulatorTest, SameSeedGivesIdenticalDatasetsOnOneAndTwoThreads) {
  Scenario scenario = SmallScenario();
  scenario.noise.sigma = {0.02, 0.002, 0.0};  // exercise the noise draws too
  const Dataset one = Simulate(scenario, 5, 1), two = Simulate(scenario, 5, 2);
  EXPECT_TRUE(SameStates(one, two));
  for (size_t t = 0; t < one.trajectories.size(); ++t) {
    const auto &oa = one.trajectories[t].world.obstacles, &ob = two.trajectories[t].world.obstacles;
    ASSERT_EQ(oa.size(), ob.size());
    for (size_t k = 0; k < oa.size(); ++k) EXPECT_EQ(oa[k].initial_centre(), ob[k].initial_centre());
  }
}

TEST(SimulatorTest, DifferentSeedsGiveDifferentDatasets) {
  const Scenario scenario = SmallScenario(4, 300);
  const Dataset a = Simulate(scenario, 5, 2), b = Simulate(scenario, 6, 2);
  EXPECT_FALSE(SameStates(a, b));
  EXPECT_NE(a.trajectories[0].world.obstacles[0].initial_centre(),
            b.trajectories[0].world.obstacles[0].initial_centre());
}

TEST(SimulatorTest, RecordsWhatGeneratedTheData) {
  Scenario scenario = SmallScenario(2, 50);
  scenario.name = "unit";
  const Dataset d = Simulate(scenario, 77, 1);
  EXPECT_EQ(d.info.scenario, "unit");
  EXPECT_EQ(d.info.seed, 77u);
  EXPECT_EQ(d.info.max_steps, 50);
  EXPECT_EQ(d.info.truth, scenario.truth);
  EXPECT_EQ(d.info.dynamics, "unicycle");
  EXPECT_EQ(d.info.observation_space, "cone");
  EXPECT_EQ(d.info.policy, "attractor-repulsor");
}

TEST(SimulatorTest, TrajectoriesEndAtTheGoalOrAtMaxSteps) {
  // Full-length runs: the agent needs about 1200 steps to cross the world.
  const Scenario scenario = SmallScenario(10, 5000);
  const Dataset d = Simulate(scenario, 3, 2);
  int reached = 0;
  for (const Trajectory& t : d.trajectories) {
    ASSERT_GE(t.states.size(), 2u);
    EXPECT_EQ(t.states.front().position, scenario.world.start.position);
    const bool at_goal = t.world.GoalReached(t.states.back().position);
    EXPECT_TRUE(at_goal || t.states.size() == static_cast<size_t>(scenario.max_steps) + 1);
    // It stops at the first state within the tolerance, not later.
    for (size_t k = 1; k + 1 < t.states.size(); ++k)
      ASSERT_FALSE(t.world.GoalReached(t.states[k].position)) << "state " << k;
    reached += at_goal;
  }
  EXPECT_GT(reached, 5);
}

TEST(SimulatorTest, ShortMaxStepsTruncates) {
  const Dataset d = Simulate(SmallScenario(3, 100), 3, 1);
  for (const Trajectory& t : d.trajectories) EXPECT_EQ(t.states.size(), 101u);
}

TEST(SimulatorTest, WithoutDetectionTheAgentDrivesStraightToTheGoal) {
  Scenario scenario = SmallScenario(3, 5000);
  scenario.truth["p_obs"] = 0.0;
  const Dataset d = Simulate(scenario, 4, 2);
  const Vec2 goal = scenario.world.goal;
  for (const Trajectory& t : d.trajectories) {
    EXPECT_TRUE(t.world.GoalReached(t.states.back().position));
    // The bearing error shrinks by the turn gain each step (0.99^k): after 1000 steps
    // the heading points at the goal, whatever obstacles lie in the way.
    ASSERT_GT(t.states.size(), 1001u);
    const AgentState& x = t.states[1000];
    const Vec2 e = goal - x.position;
    EXPECT_NEAR(WrapAngle(std::atan2(e.y(), e.x()) - x.phi), 0.0, 1e-3);
  }
  // Every trajectory is the same path: only the (unseen) obstacles differ.
  for (size_t k = 1; k < d.trajectories.size(); ++k)
    EXPECT_EQ(d.trajectories[k].states.back().position, d.trajectories[0].states.back().position);
}

TEST(SimulatorTest, SimulateTrajectoryReproducesTheDatasetTrajectory) {
  const Scenario scenario = SmallScenario(3, 400);
  const Dataset d = Simulate(scenario, 12, 2);
  const AgentModel model = PaperAgentModel();
  const auto params = ParametersFromMap(model, scenario.truth);
  const TrajectorySpec spec{scenario.h, scenario.max_steps, scenario.noise};
  const auto states = SimulateTrajectory(d.trajectories[2].world, model, params, spec, 12, 2);
  ASSERT_EQ(states.size(), d.trajectories[2].states.size());
  for (size_t k = 0; k < states.size(); ++k) EXPECT_EQ(states[k].position, d.trajectories[2].states[k].position);
  // The layout is DrawLayout's.
  const World world = DrawLayout(scenario, 12, 2);
  ASSERT_EQ(world.obstacles.size(), 30u);
  for (size_t k = 0; k < world.obstacles.size(); ++k) {
    EXPECT_EQ(world.obstacles[k].initial_centre(), d.trajectories[2].world.obstacles[k].initial_centre());
    const Vec2 c = world.obstacles[k].initial_centre();
    EXPECT_TRUE(c.x() >= 10 && c.x() <= 630 && c.y() >= 10 && c.y() <= 470) << c.transpose();
  }
}

TEST(SimulatorTest, MisuseIsNamed) {
  Scenario scenario = SmallScenario(0, 100);
  try {
    Simulate(scenario, 1, 1);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_THAT(std::string(e.what()), HasSubstr("trajectories"));
  }
  scenario = SmallScenario(1, 0);
  try {
    Simulate(scenario, 1, 1);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_THAT(std::string(e.what()), HasSubstr("max_steps"));
  }
  scenario = SmallScenario();
  scenario.truth.erase("theta_obs");
  try {
    Simulate(scenario, 1, 1);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_THAT(std::string(e.what()), HasSubstr("theta_obs"));
  }
}

}  // namespace
}  // namespace glimpse
