// The factors that together describe an agent: how it moves, what it can notice, what
// it does with what it noticed, and how noisily it acts. The simulator and the
// likelihood engine both take one AgentModel, so they can never disagree on the model.
#pragma once

#include <memory>

#include "models/action_noise.h"
#include "models/dynamics.h"
#include "models/observation_model.h"
#include "models/policy.h"

namespace glimpse {

struct AgentModel {
  std::shared_ptr<const Dynamics> dynamics;
  std::shared_ptr<const ObservationModel> observation;
  std::shared_ptr<const Policy> policy;
};

// The paper's agent: unicycle, cone observation space with Bernoulli detection, the
// attractor-repulsor policy.
AgentModel PaperAgentModel();

}  // namespace glimpse
