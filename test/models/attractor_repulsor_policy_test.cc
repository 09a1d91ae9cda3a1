// Tests for models/attractor_repulsor_policy.h: hand-computed actions of both laws and
// the switch between them.
#include "models/attractor_repulsor_policy.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

namespace glimpse {
namespace {

// The laws are a handful of flops; anything beyond round-off is a real difference.
constexpr double kActionTolerance = 1e-13;

AgentState At(double x, double y, double phi) {
  AgentState s;
  s.position = Vec2(x, y);
  s.phi = s.psi = phi;
  return s;
}

TEST(AttractorRepulsorPolicyTest, DefaultOptionsAreThePapers) {
  const AttractorRepulsorPolicy::Options o = AttractorRepulsorPolicy().options();
  EXPECT_EQ(o.vmax, 0.5);
  EXPECT_EQ(o.k_goal, 1e-4);
  EXPECT_EQ(o.k_avoid, 5e-5);
  EXPECT_EQ(o.offset, 10.0);
  EXPECT_EQ(o.k_turn, 0.01);
}

TEST(AttractorRepulsorPolicyTest, GoToGoalWithNothingDetected) {
  const AttractorRepulsorPolicy policy;
  // e = (600, 400) - (100, 100) = (500, 300); |e|^2 = 340000.
  const Action u = policy.Act(At(100, 100, 0.2), {Vec2(600, 400), 0.0}, {});
  EXPECT_NEAR(u[0], 0.5 * (1.0 - std::exp(-1e-4 * 340000.0)), kActionTolerance);
  EXPECT_NEAR(u[1], 0.01 * (std::atan2(300.0, 500.0) - 0.2), kActionTolerance);
  EXPECT_EQ(u[2], 0.0);
}

TEST(AttractorRepulsorPolicyTest, GoToGoalNearTheGoalIsSlow) {
  const AttractorRepulsorPolicy policy;
  // e = (3, 4), |e|^2 = 25, goal bearing 0.9273 rad; heading -1.
  const Action u = policy.Act(At(597, 396, -1.0), {Vec2(600, 400), 0.0}, {});
  EXPECT_NEAR(u[0], 0.5 * (1.0 - std::exp(-25e-4)), kActionTolerance);
  EXPECT_NEAR(u[1], 0.01 * (std::atan2(4.0, 3.0) + 1.0), kActionTolerance);
}

TEST(AttractorRepulsorPolicyTest, AvoidTwoDetectedObstacles) {
  const AttractorRepulsorPolicy policy;
  const AgentState x = At(100, 100, 0.1);
  // Mean centre (130, 120); e = (30, 20), d = sqrt(1300), gap = d - 10.
  const std::vector<DetectedObstacle> detected = {{Vec2(120, 130), 10.0}, {Vec2(140, 110), 10.0}};
  const Action u = policy.Act(x, {Vec2(600, 400), 0.0}, detected);
  const double d = std::sqrt(1300.0), gap = d - 10.0;
  EXPECT_NEAR(u[0], 0.5 * (1.0 - std::exp(-5e-5 * gap * gap)) * d / gap, kActionTolerance);
  // Turned -90 degrees from the bearing of the mean centre.
  EXPECT_NEAR(u[1], 0.01 * (std::atan2(20.0, 30.0) - kPi / 2 - 0.1), kActionTolerance);
}

TEST(AttractorRepulsorPolicyTest, AvoidSpeedIsZeroAtTheOffsetAndNegativeInside) {
  const AttractorRepulsorPolicy policy;
  const AgentState x = At(0, 0, 0.0);
  const std::vector<DetectedObstacle> at_offset = {{Vec2(10, 0), 10.0}};
  EXPECT_EQ(policy.Act(x, {Vec2(600, 400), 0.0}, at_offset)[0], 0.0);
  // d = 4 < offset: the law gives (1 - exp(-k 36)) * 4 / (-6) < 0.
  const std::vector<DetectedObstacle> inside = {{Vec2(0, 4), 10.0}};
  const Action u = policy.Act(x, {Vec2(600, 400), 0.0}, inside);
  EXPECT_NEAR(u[0], 0.5 * (1.0 - std::exp(-5e-5 * 36.0)) * 4.0 / -6.0, kActionTolerance);
  EXPECT_LT(u[0], 0.0);
  EXPECT_NEAR(u[1], 0.0, kActionTolerance);  // bearing pi/2, turned -pi/2: straight on
}

TEST(AttractorRepulsorPolicyTest, GoalNearerThanEveryDetectedObstacleMeansGoToGoal) {
  const AttractorRepulsorPolicy policy;
  const AgentState x = At(100, 100, 0.0);
  const PolicyContext context{Vec2(130, 100), 0.0};  // goal 30 ahead
  const std::vector<DetectedObstacle> far = {{Vec2(100, 140), 10.0}, {Vec2(60, 100), 10.0}};
  const Action with = policy.Act(x, context, far);
  const Action without = policy.Act(x, context, {});
  EXPECT_EQ(with, without);
  // One detected obstacle nearer than the goal switches to avoidance.
  const std::vector<DetectedObstacle> near = {{Vec2(100, 140), 10.0}, {Vec2(120, 100), 10.0}};
  const Action avoid = policy.Act(x, context, near);
  const double d = std::hypot(10.0, 20.0), gap = d - 10.0;  // mean centre (110, 120)
  EXPECT_NEAR(avoid[0], 0.5 * (1.0 - std::exp(-5e-5 * gap * gap)) * d / gap, kActionTolerance);
  EXPECT_NEAR(avoid[1], 0.01 * (std::atan2(20.0, 10.0) - kPi / 2), kActionTolerance);
}

TEST(AttractorRepulsorPolicyTest, HeadingNearPiAndGoalBearingNearMinusPiTurnALittle) {
  const AttractorRepulsorPolicy policy;
  // Goal straight behind-left on the -x axis, just below: bearing = -pi + 0.02.
  const double phi = kPi - 0.03;
  const AgentState x = At(500, 300, phi);
  const Vec2 goal = x.position + 100.0 * Vec2(std::cos(-kPi + 0.02), std::sin(-kPi + 0.02));
  const Action u = policy.Act(x, {goal, 0.0}, {});
  // The true difference is 0.05 rad (to the left), not -2 pi + 0.05.
  EXPECT_NEAR(u[1], 0.01 * 0.05, 1e-12);
}

}  // namespace
}  // namespace glimpse
