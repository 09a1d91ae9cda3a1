// Tests for models/scenario.h: every named scenario against the facts of the issue
// (the paper's own simulation code), written out here rather than read from the code.
#include "models/scenario.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <stdexcept>
#include <string>

namespace glimpse {
namespace {

struct Expected {
  std::string name;
  double r_obs, theta_obs, p_obs;
};

// The table: paper-obs-1..4 at p_obs 0.75, paper-prob-1..4 at (70, 0.5236),
// paper-policy with p_obs 1.
const Expected kExpected[] = {
    {"paper-obs-1", 55, 0.392, 0.75},  {"paper-obs-2", 99, 0.785, 0.75},
    {"paper-obs-3", 22, 0.523, 0.75},  {"paper-obs-4", 70, 0.262, 0.75},
    {"paper-prob-1", 70, 0.5236, 0.2}, {"paper-prob-2", 70, 0.5236, 0.4},
    {"paper-prob-3", 70, 0.5236, 0.6}, {"paper-prob-4", 70, 0.5236, 0.8},
    {"paper-policy", 70, 0.5236, 1.0},
};

TEST(ScenarioTest, EveryNamedScenarioHasThePapersTruthWorldAndBudget) {
  ASSERT_EQ(KnownScenarios().size(), std::size(kExpected));
  for (const Expected& e : kExpected) {
    const Scenario s = MakeScenario(e.name);
    EXPECT_EQ(s.name, e.name);
    ASSERT_EQ(s.truth.size(), 3u) << e.name;
    EXPECT_EQ(s.truth.at("r_obs"), e.r_obs) << e.name;
    EXPECT_EQ(s.truth.at("theta_obs"), e.theta_obs) << e.name;
    EXPECT_EQ(s.truth.at("p_obs"), e.p_obs) << e.name;
    // World 640 x 480; start (100, 100) heading 0 with a body-fixed sensor; goal (600,
    // 400) within 15; 30 obstacles of radius 10 on [10, 630] x [10, 470]; at most
    // 5000 steps of h = 1; 500 trajectories; no generation noise.
    EXPECT_EQ(s.world.bounds.min, Vec2(0, 0)) << e.name;
    EXPECT_EQ(s.world.bounds.max, Vec2(640, 480)) << e.name;
    EXPECT_EQ(s.world.start.position, Vec2(100, 100)) << e.name;
    EXPECT_EQ(s.world.start.phi, 0.0) << e.name;
    EXPECT_EQ(s.world.start.psi, 0.0) << e.name;
    EXPECT_EQ(s.world.goal, Vec2(600, 400)) << e.name;
    EXPECT_EQ(s.world.goal_tolerance, 15.0) << e.name;
    EXPECT_EQ(s.num_obstacles, 30) << e.name;
    EXPECT_EQ(s.obstacle_radius, 10.0) << e.name;
    EXPECT_EQ(s.obstacle_region.min, Vec2(10, 10)) << e.name;
    EXPECT_EQ(s.obstacle_region.max, Vec2(630, 470)) << e.name;
    EXPECT_EQ(s.h, 1.0) << e.name;
    EXPECT_EQ(s.max_steps, 5000) << e.name;
    EXPECT_EQ(s.trajectories, 500) << e.name;
    EXPECT_TRUE(s.noise.IsNoiseFree()) << e.name;
  }
}

TEST(ScenarioTest, AnUnknownNameListsTheKnownOnes) {
  try {
    MakeScenario("paper-obs-5");
    FAIL() << "an unknown scenario was made";
  } catch (const std::invalid_argument& e) {
    EXPECT_THAT(std::string(e.what()), ::testing::HasSubstr("unknown scenario 'paper-obs-5'"));
    EXPECT_THAT(std::string(e.what()), ::testing::HasSubstr("paper-obs-1, paper-obs-2"));
    EXPECT_THAT(std::string(e.what()), ::testing::HasSubstr("paper-policy"));
  }
}

TEST(ScenarioTest, ACustomScenarioIsThePapersWorldWithOtherTruth) {
  const Scenario s = PaperScenario(40.0, 0.6, 0.8);
  EXPECT_EQ(s.truth.at("r_obs"), 40.0);
  EXPECT_EQ(s.truth.at("theta_obs"), 0.6);
  EXPECT_EQ(s.truth.at("p_obs"), 0.8);
  EXPECT_EQ(s.world.goal, Vec2(600, 400));
  EXPECT_EQ(s.max_steps, 5000);
}

}  // namespace
}  // namespace glimpse
