// The world one trajectory lives in: bounds, start, goal and obstacles.
//
// A trajectory has its own World (the paper draws a new obstacle layout for every
// trajectory); the bounds, start and goal are usually shared.
#pragma once

#include <vector>

#include "models/agent_state.h"
#include "models/obstacle.h"

namespace glimpse {

struct World {
  Box bounds{Vec2(0, 0), Vec2(640, 480)};
  AgentState start;
  Vec2 goal = Vec2::Zero();
  double goal_tolerance = 15.0;  // reached when |position - goal| <= goal_tolerance
  std::vector<Obstacle> obstacles;

  bool GoalReached(const Vec2& position) const {
    return (position - goal).norm() <= goal_tolerance;
  }
};

}  // namespace glimpse
