// Action noise: turns a policy's mean action into a proper density pi(u | x, z).
//
//   pi(u | mean) = (1 - lapse) prod_k N(u_k; mean_k, sigma_k^2)
//                +      lapse  prod_k 1{lo_k <= u_k <= hi_k} / (hi_k - lo_k)
// over the dynamics' first `dim` action entries (natural log returned). The lapse term
// is a uniform "the agent did something else" component: it bounds how much a single
// unexplained step can cost, which keeps estimation robust to outliers.
//
// A dataset records the noise it was generated with (all zeros: none). Scoring needs
// sigma > 0, so noise-free data is scored with a small default (see
// DefaultScoringNoise); the maximiser does not depend on it as long as sigma is far
// below the gap between the actions of different detection outcomes.
//
//   ActionNoise noise{.sigma = {0.01, 0.001, 0}, .lapse = 0.0};
//   double lp = noise.LogDensity(u, mean, 2);
#pragma once

#include <array>
#include <span>
#include <string>

#include "models/agent_state.h"

namespace glimpse {

struct ActionNoise {
  std::array<double, 3> sigma = {0.0, 0.0, 0.0};  // per action entry; 0 = noise-free
  double lapse = 0.0;                             // in [0, 1)
  std::array<double, 3> lapse_lower = {-1.0, -0.1, -1.0};  // support of the lapse term
  std::array<double, 3> lapse_upper = {1.0, 0.1, 1.0};

  // Number of uniforms Sample consumes.
  static constexpr int kUniformsPerSample = 8;

  bool IsNoiseFree() const { return lapse == 0.0 && sigma[0] == 0.0 && sigma[1] == 0.0 && sigma[2] == 0.0; }

  // Valid for scoring: every sigma_k > 0 for k < dim, lapse in [0, 1), boxes non-empty.
  bool IsValidForScoring(int dim, std::string* why) const;

  // Natural-log density of u around mean; requires IsValidForScoring(dim).
  double LogDensity(const Action& u, const Action& mean, int dim) const;

  // A draw around mean from kUniformsPerSample uniforms in (0, 1).
  Action Sample(const Action& mean, int dim, std::span<const double> uniforms) const;
};

// Scoring noise for noise-free unicycle data: 1e-3 on v, 1e-4 on omega, no lapse.
ActionNoise DefaultScoringNoise();

// The largest sigma per action entry (v, omega, and the third) that `simulate` draws
// and a dataset may record, at step h in a world whose diagonal is `diagonal`: one
// diagonal a step on v and the third entry, pi / 4 a step on omega. Above them one
// step's noise alone would cross the world (positions grow without bound, finite but
// absurd, instead of failing), or a turn would wrap past pi often enough (beyond 4
// sigma at pi / 4: 6e-5 of the steps) that the likelihood's Gaussian, which does not
// wrap, misstates it.
std::array<double, 3> MaxRecordedSigma(double diagonal, double h);

// A recorded sigma is 0 (noise-free) or at least this: below it the squared residual
// of a step, rounding alone, over sigma^2 overflows and every likelihood is -inf.
inline constexpr double kMinRecordedSigma = 1e-9;

}  // namespace glimpse
