// Policy: the agent's noise-free control law, pi's mean, given what it detected.
//
// The likelihood engine scores a recorded action u under
//   pi(u | x, z) = ActionNoise density of u around policy.Act(x, context, z)
// so a Policy only has to say what the agent would do; the noise model (action_noise.h)
// makes it a proper density. A policy sees the detected obstacles only, never the
// others: that is what makes the observation model identifiable.
//
// How to add your own: derive from Policy and implement Act. It must be deterministic
// given its inputs (the engine evaluates it once per step and detection subset, and
// caches the result across parameter values).
#pragma once

#include <span>
#include <string>

#include "models/agent_state.h"

namespace glimpse {

struct DetectedObstacle {
  Vec2 centre = Vec2::Zero();
  double radius = 0.0;
};

struct PolicyContext {
  Vec2 goal = Vec2::Zero();
  double time = 0.0;
};

class Policy {
 public:
  virtual ~Policy() = default;
  // Essential: the mean action at `state` having detected `detected`.
  virtual Action Act(const AgentState& state, const PolicyContext& context,
                     std::span<const DetectedObstacle> detected) const = 0;
  virtual std::string name() const = 0;
};

}  // namespace glimpse
