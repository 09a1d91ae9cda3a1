// The unicycle of the paper, with a body-fixed sensor (psi = phi):
//
//   p += h v cos(phi),  q += h v sin(phi),  phi = wrap(phi + h omega)
//
// Action = (v, omega, unused). RecoverAction projects the displacement on the heading,
// v = (dp cos(phi) + dq sin(phi)) / h, and omega = wrap(phi' - phi) / h, so negative
// speeds (the avoid law produces them inside an obstacle's offset) are recovered too.
#pragma once

#include "models/dynamics.h"

namespace glimpse {

class Unicycle final : public Dynamics {
 public:
  AgentState Step(const AgentState& state, const Action& action,
                  double h) const override;
  Action RecoverAction(const AgentState& from, const AgentState& to,
                       double h) const override;
  int action_dim() const override { return 2; }
  std::string name() const override { return "unicycle"; }
};

}  // namespace glimpse
