// A valid DiffusionModel on the small random network of unet_test_weights.h, for
// tests of the model file and of the run-time policy: one encoded obstacle, a
// normaliser with distinct ranges per dimension, 4 executed actions.
#pragma once

#include "models/diffusion/diffusion_model_file.h"
#include "test/models/diffusion/unet_test_weights.h"

namespace glimpse {

inline DiffusionModel SmallDiffusionModel() {
  DiffusionModel m;
  m.observation.max_obstacles = 1;
  m.unet = SmallUnetConfig();
  m.unet.cond_dim = m.observation.cond_dim();
  m.normalizer = ActionNormalizer({-1, -2, -0.1}, {1, 2, 0.1});
  m.policy.executed_actions = 4;
  m.training_json = R"({"note":"test"})";
  m.weights = RandomUnetWeights(m.unet, 7, 0.3f);
  return m;
}

}  // namespace glimpse
