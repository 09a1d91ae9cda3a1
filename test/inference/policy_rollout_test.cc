// MeasureTrajectory (inference/policy_rollout.h): the per-roll-out metrics on short
// hand-made paths whose answers are counted by hand.
#include "inference/policy_rollout.h"

#include <gtest/gtest.h>

#include <vector>

namespace glimpse {
namespace {

World SmallWorld() {
  World w;
  w.bounds = Box{Vec2(0, 0), Vec2(100, 50)};
  w.goal = Vec2(90, 25);
  w.goal_tolerance = 5;
  w.obstacles = {Obstacle::Static(Vec2(50, 25), 10)};
  return w;
}

std::vector<AgentState> Path(std::initializer_list<Vec2> points) {
  std::vector<AgentState> states;
  for (const Vec2& p : points) states.push_back(AgentState{p, 0.0, 0.0});
  return states;
}

TEST(MeasureTrajectoryTest, CountsGoalCollisionProximityAndLeavingByHand) {
  const World w = SmallWorld();
  RolloutOptions o;  // proximity within 20 of a centre, collision within the radius
  // Distances to the obstacle centre (50, 25): 40, 15 (near), 30, 40 (at the goal).
  const auto clear = Path({Vec2(10, 25), Vec2(50, 40), Vec2(80, 25), Vec2(90, 25)});
  TrajectoryMetrics m = MeasureTrajectory(w, clear, 1.0, o);
  EXPECT_TRUE(m.reached_goal);
  EXPECT_FALSE(m.collided);
  EXPECT_FALSE(m.left_world);
  EXPECT_DOUBLE_EQ(m.proximity_rate, 1.0 / 4.0);
  EXPECT_FALSE(m.started_in_obstacle);
  // Starting 8 from the centre, inside its radius of 10, and leaving it.
  const TrajectoryMetrics inside =
      MeasureTrajectory(w, Path({Vec2(42, 25), Vec2(30, 25), Vec2(90, 25)}), 1.0, o);
  EXPECT_TRUE(inside.started_in_obstacle);
  EXPECT_TRUE(inside.collided);
  // Entering it later collides without having started in it.
  const TrajectoryMetrics later =
      MeasureTrajectory(w, Path({Vec2(30, 25), Vec2(45, 25), Vec2(90, 25)}), 1.0, o);
  EXPECT_TRUE(later.collided);
  EXPECT_FALSE(later.started_in_obstacle);

  // 15 from the centre collides once the agent's radius reaches past 5.
  o.agent_radius = 6;
  EXPECT_TRUE(MeasureTrajectory(w, clear, 1.0, o).collided);
  o.agent_radius = 4;
  EXPECT_FALSE(MeasureTrajectory(w, clear, 1.0, o).collided);

  // A point on the edge of the bounds is inside; one a little past any edge is not.
  EXPECT_FALSE(
      MeasureTrajectory(w, Path({Vec2(0, 50), Vec2(100, 0)}), 1.0, o).left_world);
  for (const Vec2& out :
       {Vec2(-0.1, 25), Vec2(100.1, 25), Vec2(10, -0.1), Vec2(10, 50.1)}) {
    const TrajectoryMetrics left =
        MeasureTrajectory(w, Path({Vec2(10, 25), out, Vec2(90, 25)}), 1.0, o);
    EXPECT_TRUE(left.left_world) << out.transpose();
    EXPECT_TRUE(left.reached_goal);  // leaving and coming back still ends at the goal
  }
}

TEST(MeasureTrajectoryTest, MovingObstaclesAreWhereTheyAreAtEachStep) {
  World w = SmallWorld();
  // From (50, 25) at 10 units a second along x: at t = 0, 1, 2 s it is at x = 50, 60, 70.
  w.obstacles = {Obstacle::ConstantVelocity(Vec2(50, 25), Vec2(10, 0), 5, w.bounds)};
  const auto path = Path({Vec2(70, 25), Vec2(70, 35), Vec2(70, 28)});
  // With h = 1 the agent meets it at step 2 (3 from its centre, under the radius 5);
  // with h = 0.5 it is at x = 60 then, 10 away, and never nearer than 10.
  EXPECT_TRUE(MeasureTrajectory(w, path, 1.0, RolloutOptions{}).collided);
  EXPECT_FALSE(MeasureTrajectory(w, path, 0.5, RolloutOptions{}).collided);
}

TEST(MeasureTrajectoryTest, AnEmptyPathHasNothingToMeasure) {
  const TrajectoryMetrics m = MeasureTrajectory(SmallWorld(), {}, 1.0, RolloutOptions{});
  EXPECT_FALSE(m.reached_goal);
  EXPECT_FALSE(m.left_world);
  EXPECT_EQ(m.proximity_rate, 0.0);
}

}  // namespace
}  // namespace glimpse
