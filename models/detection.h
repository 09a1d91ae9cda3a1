// Detection: each obstacle with membership w in the observation space is noticed
// independently at each step, without memory, with probability
//
//   q = p_obs * w,   p_obs in [0, 1].
//
// A detection outcome z is the set of noticed obstacles, so for candidates i with
// probabilities q_i, O(z | x) = prod_{i in z} q_i prod_{i not in z} (1 - q_i). This
// is the factor the paper's published code got wrong: it ignored how many obstacles
// were visible, scoring every z as if the others did not exist.
#pragma once

#include <cmath>
#include <cstdint>
#include <span>

#include "models/parameter.h"

namespace glimpse {

template <typename T>
T DetectionProbability(const T& p_obs, const T& membership) {
  return p_obs * membership;
}

inline ParameterSpec DetectionParameter() {
  return {"p_obs", 0.01, 1.0, "probability of noticing an obstacle inside the space"};
}

// log O(z | x) for the subset `mask` of up to 64 candidates with probabilities q (bit
// i of mask set when candidate i is detected): the definition the engine's subset sums
// (inference/subset_marginal.h) are tested against.
inline double LogDetectionProbability(std::span<const double> q, uint64_t mask) {
  double log_p = 0.0;
  for (size_t i = 0; i < q.size(); ++i)
    log_p += std::log((mask >> i) & 1u ? q[i] : 1.0 - q[i]);
  return log_p;
}
}  // namespace glimpse
