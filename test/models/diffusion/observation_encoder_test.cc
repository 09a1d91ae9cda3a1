#include "models/diffusion/observation_encoder.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "models/geometry.h"

namespace glimpse {
namespace {

TEST(ObservationEncoderTest, FrameByHandNearestFirstAndMasked) {
  ObservationEncoderConfig c;
  c.max_obstacles = 2;
  c.position_scale = 100.0;
  c.obstacle_scale = 10.0;
  ObservationFrame f;
  f.state.position = Vec2(10, 20);
  f.state.phi = 0.5;
  f.state.psi = -0.25;
  f.goal = Vec2(110, 70);
  f.detected = {{Vec2(40, 20), 5.0}, {Vec2(10, 30), 2.0}, {Vec2(90, 90), 1.0}};
  std::vector<float> out(c.frame_dim());
  ASSERT_EQ(out.size(), 16u);
  EncodeFrame(f, c, out);
  const std::vector<float> expected = {0.1f, 0.2f, std::cos(0.5f), std::sin(0.5f),
                                       std::cos(-0.25f), std::sin(-0.25f), 1.0f, 0.5f,
                                       // nearest: (10, 30) at 10, then (40, 20) at 30
                                       0.0f, 1.0f, 0.2f, 1.0f, 3.0f, 0.0f, 0.5f, 1.0f};
  for (size_t i = 0; i < out.size(); ++i) EXPECT_NEAR(out[i], expected[i], 1e-6) << i;

  f.detected.clear();
  EncodeFrame(f, c, out);
  for (size_t i = 8; i < out.size(); ++i) EXPECT_EQ(out[i], 0.0f);  // nothing seen
}

TEST(ObservationEncoderTest, HistoryOldestFirstRepeatingTheFirstFrame) {
  ObservationEncoderConfig c;
  c.max_obstacles = 0;
  c.observation_steps = 3;
  c.position_scale = 1.0;
  std::vector<ObservationFrame> h(2);
  h[0].state.position = Vec2(1, 0);
  h[1].state.position = Vec2(2, 0);
  std::vector<float> out(c.cond_dim());
  EncodeHistory(h, c, out);
  EXPECT_EQ(out[0], 1.0f);   // repeated oldest
  EXPECT_EQ(out[8], 1.0f);   // oldest
  EXPECT_EQ(out[16], 2.0f);  // now
  EXPECT_THROW(EncodeHistory(std::span<const ObservationFrame>(), c, out), std::invalid_argument);
  std::vector<float> short_out(3);
  EXPECT_THROW(EncodeHistory(h, c, short_out), std::invalid_argument);
}

TEST(ObservationEncoderTest, AgentFrameByHand) {
  ObservationEncoderConfig c;
  c.max_obstacles = 1;
  c.position_scale = 100.0;
  c.obstacle_scale = 10.0;
  c.frame = PolicyFrame::kAgent;
  ObservationFrame f;
  f.state.position = Vec2(10, 20);
  f.state.phi = f.state.psi = kPi / 2;  // facing +y: left is -x
  f.goal = Vec2(10, 120);               // straight ahead, 100 away
  f.detected = {{Vec2(0, 20), 5.0}};    // 10 to the left
  std::vector<float> out(c.frame_dim());
  EncodeFrame(f, c, out);
  const std::vector<float> expected = {0, 0, 1, 0, 1, 0, 1, 0, 0, 1, 0.5f, 1};
  for (size_t i = 0; i < out.size(); ++i) EXPECT_NEAR(out[i], expected[i], 1e-6) << i;

  // An older frame seen from a later decision: 5 behind and turned 0.25 to the right.
  AgentState now = f.state;
  now.position = Vec2(10, 25);
  now.psi = kPi / 2 + 0.25;
  EncodeFrame(f, now, c, out);
  const Vec2 goal = LocalFrame(now.position, now.psi)(f.goal) / 100.0;
  const Vec2 seen = LocalFrame(now.position, now.psi)(Vec2(0, 20)) / 10.0;
  const std::vector<float> older = {static_cast<float>(-5 * std::cos(0.25) / 100),
                                    static_cast<float>(5 * std::sin(0.25) / 100),
                                    std::cos(-0.25f), std::sin(-0.25f), std::cos(-0.25f),
                                    std::sin(-0.25f), static_cast<float>(goal.x()),
                                    static_cast<float>(goal.y()), static_cast<float>(seen.x()),
                                    static_cast<float>(seen.y()), 0.5f, 1};
  for (size_t i = 0; i < out.size(); ++i) EXPECT_NEAR(out[i], older[i], 1e-6) << i;
}

// Moving and turning the whole scene (agent, goal, obstacles, history) changes nothing
// the policy sees in the agent and goal frames, and changes what it sees in the world
// frame.
TEST(ObservationEncoderTest, AgentAndGoalFramesAreInvariantToMovingTheWholeScene) {
  std::vector<ObservationFrame> h(2);
  h[0].state.position = Vec2(100, 80);
  h[0].state.phi = h[0].state.psi = 0.3;
  h[1].state.position = Vec2(104, 82);
  h[1].state.phi = h[1].state.psi = 0.45;
  for (ObservationFrame& f : h) {
    f.goal = Vec2(600, 400);
    f.detected = {{Vec2(140, 95), 10.0}, {Vec2(120, 110), 10.0}};
  }
  const double turn = 2.2;
  const Vec2 shift(-37, 51);
  const LocalFrame inverse(Vec2::Zero(), -turn);  // Rotate() turns by +turn
  auto move = [&](Vec2 p) { return Vec2(inverse.Rotate(p) + shift); };
  std::vector<ObservationFrame> moved = h;
  for (ObservationFrame& f : moved) {
    f.state.position = move(f.state.position);
    f.state.phi = WrapAngle(f.state.phi + turn);
    f.state.psi = WrapAngle(f.state.psi + turn);
    f.goal = move(f.goal);
    for (DetectedObstacle& o : f.detected) o.centre = move(o.centre);
  }
  for (PolicyFrame frame : {PolicyFrame::kAgent, PolicyFrame::kGoal, PolicyFrame::kWorld}) {
    ObservationEncoderConfig c;
    c.frame = frame;
    std::vector<float> a(c.cond_dim()), b(c.cond_dim());
    EncodeHistory(h, c, a);
    EncodeHistory(moved, c, b);
    double largest = 0;
    for (size_t i = 0; i < a.size(); ++i) largest = std::max<double>(largest, std::abs(a[i] - b[i]));
    if (frame == PolicyFrame::kWorld) EXPECT_GT(largest, 0.1);
    else EXPECT_LT(largest, 1e-5) << PolicyFrameName(frame);
  }
}

TEST(ObservationEncoderTest, ActionsRotateIntoTheAgentFrameAndBack) {
  ObservationEncoderConfig c;
  c.frame = PolicyFrame::kAgent;
  AgentState now;
  now.position = Vec2(5, 5);  // translation does not move a displacement
  now.psi = kPi / 2;
  std::vector<float> a = {0, 2, 0.1f, -3, 0, -0.2f};  // forward 2; then 3 to the left
  const std::vector<float> world = a;
  const Vec2 goal(50, 5);  // off the heading: the agent frame must not turn to it
  ActionsToPolicyFrame(c, now, goal, a);
  const std::vector<float> expected = {2, 0, 0.1f, 0, 3, -0.2f};
  for (size_t i = 0; i < a.size(); ++i) EXPECT_NEAR(a[i], expected[i], 1e-6) << i;
  ActionsToWorld(c, now, goal, a);
  for (size_t i = 0; i < a.size(); ++i) EXPECT_NEAR(a[i], world[i], 1e-6) << i;
  c.frame = PolicyFrame::kWorld;
  ActionsToPolicyFrame(c, now, goal, a);
  for (size_t i = 0; i < a.size(); ++i) EXPECT_NEAR(a[i], world[i], 1e-6) << i;
  std::vector<float> not_triples(4);
  EXPECT_THROW(ActionsToWorld(c, now, goal, not_triples), std::invalid_argument);
}

// The goal frame by hand: the agent at (100, 100) heading 0.3, the goal straight above
// it at (100, 420), so x points along the world's +y (a turn of pi / 2): the goal lies
// 320 ahead, an obstacle 10 to the world's right of the agent (+x) lies 10 to the
// frame's right (-y), and the heading is 0.3 - pi / 2 in it. Unlike the agent frame,
// turning the sensor alone changes only the two heading features.
TEST(ObservationEncoderTest, GoalFrameByHand) {
  ObservationEncoderConfig c;
  c.frame = PolicyFrame::kGoal;
  c.max_obstacles = 1;
  c.position_scale = 100.0;
  c.obstacle_scale = 10.0;
  ObservationFrame f;
  f.state.position = Vec2(100, 100);
  f.state.phi = f.state.psi = 0.3;
  f.goal = Vec2(100, 420);
  f.detected = {{Vec2(110, 100), 5.0}};
  std::vector<float> out(c.frame_dim());
  EncodeFrame(f, c, out);
  const double heading = 0.3 - kPi / 2;
  const std::vector<double> expected = {0, 0, std::cos(heading), std::sin(heading),
                                        std::cos(heading), std::sin(heading), 3.2, 0,
                                        0, -1, 0.5, 1};
  ASSERT_EQ(out.size(), expected.size());
  for (size_t i = 0; i < out.size(); ++i) EXPECT_NEAR(out[i], expected[i], 1e-6) << i;

  ObservationFrame turned = f;
  turned.state.phi = turned.state.psi = -1.1;
  std::vector<float> again(c.frame_dim());
  EncodeFrame(turned, c, again);
  for (size_t i = 0; i < out.size(); ++i) {
    if (i < 2 || i > 5) {
      EXPECT_EQ(again[i], out[i]) << i;
    }
  }
}

TEST(ObservationEncoderTest, ActionsRotateIntoTheGoalFrameAndBack) {
  ObservationEncoderConfig c;
  c.frame = PolicyFrame::kGoal;
  AgentState now;
  now.position = Vec2(5, 5);
  now.psi = 0.7;  // the heading plays no part
  const Vec2 goal(5, 9);  // straight up: x of the frame is the world's +y
  std::vector<float> a = {0, 2, 0.1f, -3, 0, -0.2f};  // towards the goal 2; 3 to its left
  const std::vector<float> world = a;
  ActionsToPolicyFrame(c, now, goal, a);
  const std::vector<float> expected = {2, 0, 0.1f, 0, 3, -0.2f};
  for (size_t i = 0; i < a.size(); ++i) EXPECT_NEAR(a[i], expected[i], 1e-6) << i;
  ActionsToWorld(c, now, goal, a);
  for (size_t i = 0; i < a.size(); ++i) EXPECT_NEAR(a[i], world[i], 1e-6) << i;
}

TEST(ObservationEncoderTest, FrameNamesRoundTrip) {
  for (PolicyFrame f : {PolicyFrame::kWorld, PolicyFrame::kAgent, PolicyFrame::kGoal}) {
    PolicyFrame parsed = f == PolicyFrame::kWorld ? PolicyFrame::kAgent : PolicyFrame::kWorld;
    ASSERT_TRUE(ParsePolicyFrame(PolicyFrameName(f), &parsed));
    EXPECT_EQ(parsed, f);
  }
  PolicyFrame unused;
  EXPECT_FALSE(ParsePolicyFrame("body", &unused));
}

}  // namespace
}  // namespace glimpse
