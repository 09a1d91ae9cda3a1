#include "models/attractor_repulsor_policy.h"

#include <cmath>
#include <limits>

namespace glimpse {

Action AttractorRepulsorPolicy::Act(const AgentState& state, const PolicyContext& context,
                                    std::span<const DetectedObstacle> detected) const {
  const Options& o = options_;
  const Vec2 to_goal = context.goal - state.position;
  const double goal_distance = to_goal.norm();

  double nearest = std::numeric_limits<double>::infinity();
  Vec2 mean = Vec2::Zero();
  for (const DetectedObstacle& obstacle : detected) {
    nearest = std::min(nearest, (obstacle.centre - state.position).norm());
    mean += obstacle.centre;
  }

  if (detected.empty() || goal_distance < nearest) {
    const double v = o.vmax * (1.0 - std::exp(-o.k_goal * goal_distance * goal_distance));
    const double heading = std::atan2(to_goal.y(), to_goal.x());
    return Action(v, o.k_turn * WrapAngle(heading - state.phi), 0.0);
  }

  const Vec2 e = mean / static_cast<double>(detected.size()) - state.position;
  const double d = e.norm();
  const double gap = d - o.offset;
  const double v =
      gap == 0.0 ? 0.0 : o.vmax * (1.0 - std::exp(-o.k_avoid * gap * gap)) * d / gap;
  const double heading = std::atan2(e.y(), e.x()) - 0.5 * kPi;
  return Action(v, o.k_turn * WrapAngle(heading - state.phi), 0.0);
}

}  // namespace glimpse
