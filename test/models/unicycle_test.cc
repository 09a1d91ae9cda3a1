// Tests for models/unicycle.h: a hand-computed step, and RecoverAction inverting Step.
#include "models/unicycle.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace glimpse {
namespace {

// Round-off of one step on coordinates of a few hundred world units.
constexpr double kStateTolerance = 1e-12;
// Recovered actions: the displacement is formed by subtracting positions ~ 1e2, so a
// few ulps of 1e2 divided by h.
constexpr double kActionTolerance = 1e-11;

TEST(UnicycleTest, HandComputedStep) {
  const Unicycle unicycle;
  AgentState x;
  x.position = Vec2(100.0, 50.0);
  x.phi = x.psi = kPi / 6;  // 30 degrees
  const AgentState next = unicycle.Step(x, Action(2.0, 0.1, 0.0), 0.5);
  // p += h v (cos 30, sin 30) = 0.5 * 2 * (sqrt(3)/2, 1/2)
  EXPECT_NEAR(next.position.x(), 100.0 + std::sqrt(3.0) / 2.0, kStateTolerance);
  EXPECT_NEAR(next.position.y(), 50.5, kStateTolerance);
  EXPECT_NEAR(next.phi, kPi / 6 + 0.05, kStateTolerance);
  EXPECT_EQ(next.psi, next.phi);  // body-fixed sensor
}

TEST(UnicycleTest, StepWrapsHeadingAcrossPi) {
  const Unicycle unicycle;
  AgentState x;
  x.phi = x.psi = 3.1;
  const AgentState next = unicycle.Step(x, Action(0.0, 0.1, 0.0), 1.0);
  EXPECT_NEAR(next.phi, 3.2 - 2.0 * kPi, kStateTolerance);
  EXPECT_GT(next.phi, -kPi);
  EXPECT_LE(next.phi, kPi);
}

TEST(UnicycleTest, ActionDimensionIsTwo) { EXPECT_EQ(Unicycle().action_dim(), 2); }

void ExpectRoundTrip(const AgentState& x, const Action& u, double h) {
  const Unicycle unicycle;
  const Action recovered = unicycle.RecoverAction(x, unicycle.Step(x, u, h), h);
  EXPECT_NEAR(recovered[0], u[0], kActionTolerance) << "v; phi " << x.phi << " u " << u.transpose();
  EXPECT_NEAR(recovered[1], u[1], kActionTolerance) << "omega; phi " << x.phi << " u " << u.transpose();
  EXPECT_EQ(recovered[2], 0.0);
}

TEST(UnicycleTest, RecoverActionInvertsStepOnHandPickedActions) {
  AgentState x;
  x.position = Vec2(320.0, 240.0);
  x.phi = x.psi = 0.3;
  ExpectRoundTrip(x, Action(0.5, 0.01, 0.0), 1.0);
  ExpectRoundTrip(x, Action(-0.4, -0.02, 0.0), 1.0);  // reversing, turning right
  ExpectRoundTrip(x, Action(0.0, 0.0, 0.0), 1.0);
  // Heading just below pi turning left: phi wraps to just above -pi.
  x.phi = x.psi = kPi - 0.005;
  ExpectRoundTrip(x, Action(0.5, 0.01, 0.0), 1.0);
  // Heading just above -pi turning right: phi wraps to just below pi.
  x.phi = x.psi = -kPi + 0.005;
  ExpectRoundTrip(x, Action(-0.5, -0.01, 0.0), 1.0);
  ExpectRoundTrip(x, Action(0.3, -0.02, 0.0), 0.5);
}

TEST(UnicycleTest, RecoverActionInvertsStepOnRandomActions) {
  std::mt19937_64 rng(17);
  std::uniform_real_distribution<double> pos(0.0, 640.0), angle(-kPi, kPi), speed(-1.0, 1.0),
      turn(-0.2, 0.2), step(0.1, 2.0);
  for (int i = 0; i < 2000; ++i) {
    AgentState x;
    x.position = Vec2(pos(rng), pos(rng));
    x.phi = x.psi = angle(rng);
    ExpectRoundTrip(x, Action(speed(rng), turn(rng), 0.0), step(rng));
  }
}

}  // namespace
}  // namespace glimpse
