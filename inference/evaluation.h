// Evaluation of an estimate the way the paper does it: regenerate every trajectory of
// a dataset on its own obstacle layout with the estimated parameters (fresh detection
// draws, from `seed`), and compare each to the original by normalised Frechet distance.
// The draws are keyed apart from the simulator's, so they are fresh whatever the seed,
// including the dataset's own.
//
//   EvaluationResult r = EvaluateEstimate(data, PaperAgentModel(), params, {});
//   std::cout << r.mean << " +/- " << r.std;
#pragma once

#include <cstdint>
#include <functional>
#include <span>
#include <vector>

#include "models/agent_model.h"
#include "models/dataset.h"

namespace glimpse {

struct EvaluationOptions {
  uint64_t seed = 1000003;  // detection draws of the regenerated trajectories
  int threads = 0;
  std::function<void(size_t, size_t)> progress;
};

struct EvaluationResult {
  double mean = 0.0;
  double std = 0.0;  // population standard deviation over trajectories
  std::vector<double> per_trajectory;
};

EvaluationResult EvaluateEstimate(const Dataset& data, const AgentModel& model,
                                  std::span<const double> params,
                                  const EvaluationOptions& options);

}  // namespace glimpse
