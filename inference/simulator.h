// The simulator: rolls an AgentModel forward in a World, one step of h at a time.
//
// At step t (time t h) the agent at x_t senses every obstacle centre c_k(t h) in its
// sensor frame, notices obstacle k when U(seed, detection, trajectory, t, k) < q_k,
// acts u_t = noise(policy(x_t, noticed)), and moves x_{t+1} = dynamics(x_t, u_t). It
// stops when the goal is reached or after max_steps actions. Every random number is
// addressed (random_stream.h), so the same seed gives the same dataset on any number of
// threads, and a trajectory can be regenerated alone.
//
//   Scenario scenario = MakeScenario("paper-obs-1");
//   SimulationOptions options;  options.seed = 7;
//   Dataset data = SimulateScenario(scenario, PaperAgentModel(), options);
#pragma once

#include <cstdint>
#include <functional>
#include <span>

#include "models/agent_model.h"
#include "models/dataset.h"
#include "models/scenario.h"
#include "inference/random_stream.h"

namespace glimpse {

struct SimulationOptions {
  uint64_t seed = 1;
  int threads = 0;  // 0: all hardware threads
  // Called now and then with (trajectories done, total); may be empty.
  std::function<void(size_t, size_t)> progress;
};

struct TrajectorySpec {
  double h = 1.0;
  int max_steps = 5000;
  ActionNoise noise;  // generation noise
};

// The obstacles an agent at `state` notices at step t (time t h): each obstacle whose
// detection probability q_k is positive, when U(detection draws, trajectory, t, k) < q_k.
// The simulator, the demonstrations of the diffusion policy and its roll-outs share
// this, so the same seed notices the same obstacles in all three.
void NoticeObstacles(const World& world, const DetectionFunction& detection,
                     const RandomStream& detection_draws, uint32_t trajectory, int t,
                     double time, const AgentState& state,
                     std::vector<DetectedObstacle>& noticed);

// One trajectory in `world` with parameters `params` (the observation model's order).
// `trajectory` and `seed` address the detection and noise draws.
std::vector<AgentState> SimulateTrajectory(const World& world, const AgentModel& model,
                                           std::span<const double> params,
                                           const TrajectorySpec& spec, uint64_t seed,
                                           uint32_t trajectory);

// The same agent carried on from `from` at step t0, for at most `steps` steps (fewer if
// it reaches the goal), drawing detections and noise for steps t0, t0 + 1, ... as
// SimulateTrajectory does: the states from `from` on. SimulateTrajectory is
// ContinueTrajectory from world.start at step 0 for spec.max_steps steps. Relabelling
// noisy demonstrations with what the noise-free agent would have done from each of
// their states (demonstrations.h) is ContinueTrajectory with a noise-free spec.
std::vector<AgentState> ContinueTrajectory(const World& world, const AgentModel& model,
                                           const DetectionFunction& detection,
                                           const TrajectorySpec& spec, uint64_t seed,
                                           uint32_t trajectory, const AgentState& from,
                                           int t0, int steps);

// The obstacle layout of trajectory `index`: the scenario's world with num_obstacles
// static discs uniform on obstacle_region.
World DrawLayout(const Scenario& scenario, uint64_t seed, uint32_t index);

// Parameters of `model` in its order, from a name -> value map. Throws
// std::invalid_argument naming the first missing parameter.
std::vector<double> ParametersFromMap(const AgentModel& model,
                                      const std::map<std::string, double>& values);

Dataset SimulateScenario(const Scenario& scenario, const AgentModel& model,
                         const SimulationOptions& options);

}  // namespace glimpse
