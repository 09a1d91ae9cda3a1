// The fixture most tests share: a few short trajectories of the paper's scenario
// (its world, obstacles and policy) at given observation parameters, simulated with
// an explicit seed and thread count.
//
//   const auto data = SmallPaperDataset({.r_obs = 40, .theta_obs = 0.5, .p_obs = 0.7,
//                                        .trajectories = 4, .max_steps = 500, .seed = 31});
#pragma once

#include <cstdint>
#include <memory>

#include "inference/simulator.h"
#include "models/action_noise.h"
#include "models/agent_model.h"
#include "models/scenario.h"

namespace glimpse::testing {

struct SmallPaperDatasetSpec {
  double r_obs = 0.0;
  double theta_obs = 0.0;
  double p_obs = 0.0;
  int trajectories = 0;
  int max_steps = 0;
  uint64_t seed = 0;
  int threads = 1;
  ActionNoise noise = {};  // generation noise (default: none, as in the paper)
};

inline Dataset SimulateSmallPaperDataset(const SmallPaperDatasetSpec& spec) {
  Scenario scenario = PaperScenario(spec.r_obs, spec.theta_obs, spec.p_obs);
  scenario.trajectories = spec.trajectories;
  scenario.max_steps = spec.max_steps;
  scenario.noise = spec.noise;
  SimulationOptions options;
  options.seed = spec.seed;
  options.threads = spec.threads;
  return SimulateScenario(scenario, PaperAgentModel(), options);
}

inline std::shared_ptr<const Dataset> SmallPaperDataset(
    const SmallPaperDatasetSpec& spec) {
  return std::make_shared<const Dataset>(SimulateSmallPaperDataset(spec));
}

}  // namespace glimpse::testing
