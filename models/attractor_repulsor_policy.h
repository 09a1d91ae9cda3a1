// The reference attractor-repulsor policy of the paper's simulation code.
//
// Go to goal (e = goal - p):
//   v = vmax (1 - exp(-k_goal |e|^2)),  omega = k_turn wrap(atan2(e) - phi)
// Avoid (o = mean of the detected centres, e = o - p, d = |e|):
//   v = vmax (1 - exp(-k_avoid (d - offset)^2)) d / (d - offset)
//   omega = k_turn wrap(atan2(e) - pi/2 - phi)       (e turned by -90 degrees)
// Switch: go to goal when nothing is detected or the goal is nearer than every
// detected centre; otherwise avoid. At d == offset exactly the avoid speed is its
// limit, 0.
#pragma once

#include "models/policy.h"

namespace glimpse {

class AttractorRepulsorPolicy final : public Policy {
 public:
  struct Options {
    double vmax = 0.5;       // world units per time unit
    double k_goal = 1e-4;    // attractor gain in the speed law
    double k_avoid = 5e-5;   // repulsor gain in the speed law
    double offset = 10.0;    // the obstacle radius the avoid law was tuned for
    double k_turn = 0.01;    // proportional heading gain
  };

  AttractorRepulsorPolicy() = default;
  explicit AttractorRepulsorPolicy(const Options& options) : options_(options) {}

  Action Act(const AgentState& state, const PolicyContext& context,
             std::span<const DetectedObstacle> detected) const override;
  std::string name() const override { return "attractor-repulsor"; }
  const Options& options() const { return options_; }

 private:
  Options options_;
};

}  // namespace glimpse
