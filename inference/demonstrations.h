// Behaviour-cloning samples from a dataset: at each recorded step t, what the agent
// had observed (the last observation_steps frames, action_stride steps apart) and the
// horizon displacements it then made, each over action_stride steps:
//   a_k = (p_{t+(k+1)s} - p_{t+ks}, wrap(psi_{t+(k+1)s} - psi_{t+ks})),  k < horizon,
// indices clamped to the trajectory's ends (the agent stands still after the goal),
// expressed in the encoder's frame at step t (observation_encoder.h: world or agent).
// What the agent had detected at step t is re-drawn exactly as the simulator drew it
// (NoticeObstacles with the dataset's seed and truth), so a simulated dataset gives the
// policy exactly the obstacles the demonstrator noticed, and never others.
//
//   Demonstrations demos = BuildDemonstrations(data, PaperAgentModel(), options, ids);
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "models/agent_model.h"
#include "models/dataset.h"
#include "models/diffusion/observation_encoder.h"

namespace glimpse {

struct DemonstrationOptions {
  ObservationEncoderConfig observation;
  int action_stride = 2;  // simulation steps per action
  int horizon = 16;       // actions per sample
  int frame_step = 1;     // use every frame_step-th step as a sample start
};

struct Demonstrations {
  int cond_dim = 0;
  int horizon = 0;
  static constexpr int kActionDim = 3;
  std::vector<float> conditions;       // size() * cond_dim
  std::vector<float> actions;          // size() * horizon * kActionDim, raw units, policy frame
  std::vector<uint32_t> trajectory;    // the dataset trajectory of each sample

  size_t size() const { return trajectory.size(); }
};

// Samples from the trajectories `ids` of `data`. Throws std::invalid_argument when the
// dataset has no steps there, or when its truth lacks a parameter of the model.
Demonstrations BuildDemonstrations(const Dataset& data, const AgentModel& model,
                                   const DemonstrationOptions& options,
                                   std::span<const uint32_t> ids);

// Of `ids`, those whose last state reached the goal, in the same order: behaviour
// cloning from successful demonstrations only (a reference that orbits an obstacle
// until the step limit would otherwise teach orbiting).
std::vector<uint32_t> GoalReachingTrajectories(const Dataset& data, std::span<const uint32_t> ids);

// The trajectories of a dataset split in two by a seeded shuffle, never by frame:
// `validation_fraction` of them (at least one when there are two or more) go to
// validation.
void SplitTrajectories(size_t count, double validation_fraction, uint64_t seed,
                       std::vector<uint32_t>& training, std::vector<uint32_t>& validation);

}  // namespace glimpse
