// Named simulation scenarios, with the facts of the paper's own simulation code.
//
// Every paper scenario: world 640 x 480, start (100, 100) heading 0, goal (600, 400)
// reached within 15, at most 5000 steps of h = 1, and 30 obstacles of radius 10 whose
// centres are uniform on [10, 630] x [10, 470], a new layout for every trajectory.
//
//   paper-obs-1..4   (r_obs, theta_obs) = (55, .392) (99, .785) (22, .523) (70, .262),
//                    p_obs = 0.75
//   paper-prob-1..4  p_obs = 0.2, 0.4, 0.6, 0.8 with (r_obs, theta_obs) = (70, 0.5236)
//   paper-policy     p_obs = 1, (70, 0.5236)
// theta_obs is the half-angle everywhere. Actions are noise-free, as in the paper.
#pragma once

#include <map>
#include <string>
#include <vector>

#include "models/action_noise.h"
#include "models/world.h"

namespace glimpse {

struct Scenario {
  std::string name = "custom";
  World world;                   // bounds, start, goal, tolerance; obstacles unused
  int num_obstacles = 30;
  double obstacle_radius = 10.0;
  Box obstacle_region{Vec2(10, 10), Vec2(630, 470)};  // centres drawn uniformly here
  double h = 1.0;
  int max_steps = 5000;
  int trajectories = 500;
  std::map<std::string, double> truth;  // r_obs, theta_obs, p_obs
  ActionNoise noise;                    // generation noise (default: none)
};

// The paper's world with the given observation parameters.
Scenario PaperScenario(double r_obs, double theta_obs, double p_obs);

// Throws std::invalid_argument listing the known names if `name` is unknown.
Scenario MakeScenario(const std::string& name);

std::vector<std::string> KnownScenarios();

}  // namespace glimpse
