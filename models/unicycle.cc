#include "models/unicycle.h"

#include <cmath>

namespace glimpse {

AgentState Unicycle::Step(const AgentState& state, const Action& action, double h) const {
  AgentState next;
  const double v = action[0], omega = action[1];
  next.position = state.position + h * v * Vec2(std::cos(state.phi), std::sin(state.phi));
  next.phi = WrapAngle(state.phi + h * omega);
  next.psi = next.phi;
  return next;
}

Action Unicycle::RecoverAction(const AgentState& from, const AgentState& to,
                               double h) const {
  const Vec2 d = to.position - from.position;
  const double v = (d.x() * std::cos(from.phi) + d.y() * std::sin(from.phi)) / h;
  const double omega = WrapAngle(to.phi - from.phi) / h;
  return Action(v, omega, 0.0);
}

}  // namespace glimpse
