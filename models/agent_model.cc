#include "models/agent_model.h"

#include "models/attractor_repulsor_policy.h"
#include "models/cone_observation_space.h"
#include "models/unicycle.h"

namespace glimpse {

AgentModel PaperAgentModel() {
  AgentModel model;
  model.dynamics = std::make_shared<Unicycle>();
  model.observation =
      std::make_shared<ObservationModel>(std::make_shared<ConeObservationSpace>());
  model.policy = std::make_shared<AttractorRepulsorPolicy>();
  return model;
}

}  // namespace glimpse
