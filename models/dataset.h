// A dataset: recorded trajectories, the world each was recorded in, and what generated
// them (truth, noise, seed), as written by `glimpse simulate` (format: dataset_io.h).
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "models/action_noise.h"
#include "models/world.h"

namespace glimpse {

struct Trajectory {
  World world;                     // this trajectory's obstacle layout, start and goal
  std::vector<AgentState> states;  // x_0 .. x_T; T actions
};

struct DatasetInfo {
  std::string scenario = "custom";
  uint64_t seed = 0;
  double h = 1.0;       // step duration
  int max_steps = 5000;
  std::string dynamics = "unicycle";
  std::string observation_space = "cone";
  std::string policy = "attractor-repulsor";
  std::map<std::string, double> truth;  // parameter name -> generating value
  ActionNoise noise;                    // the noise the actions were generated with
};

struct Dataset {
  DatasetInfo info;
  std::vector<Trajectory> trajectories;

  size_t num_steps() const {
    size_t n = 0;
    for (const Trajectory& t : trajectories) n += t.states.empty() ? 0 : t.states.size() - 1;
    return n;
  }
};

}  // namespace glimpse
