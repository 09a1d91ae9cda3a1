// Dynamics: how an action moves the agent over one step of duration h.
//
// The likelihood engine never sees actions directly: a dataset records states, and the
// engine recovers each action from two consecutive states through RecoverAction, which
// must invert Step exactly (up to round-off) on the actions the model can produce.
//
// How to add your own: derive from Dynamics, implement the three essentials below, and
// hand an instance to SimulatorOptions / the likelihood engine. Nothing else changes.
//
//   Unicycle dynamics;
//   AgentState next = dynamics.Step(state, Action(0.5, 0.01, 0), 1.0);
//   Action u = dynamics.RecoverAction(state, next, 1.0);  // == (0.5, 0.01, 0)
#pragma once

#include <string>

#include "models/agent_state.h"

namespace glimpse {

class Dynamics {
 public:
  virtual ~Dynamics() = default;

  // Essential: the state after applying `action` for `h` time units. Angles wrapped.
  virtual AgentState Step(const AgentState& state, const Action& action,
                          double h) const = 0;

  // Essential: the action that takes `from` to `to` in one step of length h.
  virtual Action RecoverAction(const AgentState& from, const AgentState& to,
                               double h) const = 0;

  // Essential: how many entries of Action are meaningful (the rest are zero).
  virtual int action_dim() const = 0;

  virtual std::string name() const = 0;
};

}  // namespace glimpse
