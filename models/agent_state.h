// The agent's state and action, shared by dynamics, observation spaces and policies.
//
// State: position (world units), body heading `phi` and sensor orientation `psi`
// (radians). A body-fixed sensor has psi == phi (the unicycle of the paper's
// simulations); psi is a state of its own so that a sensor that turns independently
// (a pan camera, a human's gaze) is representable: the cone points along psi, and a
// dataset records psi beside phi. Only the unicycle's dynamics are built so far.
//
// Action: up to three controls whose meaning belongs to the dynamics (unicycle:
// forward speed v and turn rate omega; the third entry is unused there). A fixed-size
// vector keeps the hot loops free of allocation.
#pragma once

#include <Eigen/Core>

#include "models/geometry.h"

namespace glimpse {

struct AgentState {
  Vec2 position = Vec2::Zero();
  double phi = 0.0;  // body heading
  double psi = 0.0;  // sensor orientation
};

using Action = Eigen::Vector3d;

}  // namespace glimpse
