#include "models/action_noise.h"

#include <cmath>

#include "models/geometry.h"

namespace glimpse {

bool ActionNoise::IsValidForScoring(int dim, std::string* why) const {
  for (int k = 0; k < dim; ++k) {
    if (!(sigma[k] > 0.0) || !std::isfinite(sigma[k])) {
      if (why) *why = "sigma[" + std::to_string(k) + "] = " + std::to_string(sigma[k]) +
                      "; must be > 0 to score actions";
      return false;
    }
    if (lapse > 0.0 && !(lapse_upper[k] > lapse_lower[k])) {
      if (why) *why = "lapse box of action entry " + std::to_string(k) + " is empty";
      return false;
    }
  }
  if (!(lapse >= 0.0 && lapse < 1.0)) {
    if (why) *why = "lapse = " + std::to_string(lapse) + "; must be in [0, 1)";
    return false;
  }
  return true;
}

std::array<double, 3> MaxRecordedSigma(double diagonal, double h) {
  return {diagonal / h, 0.25 * kPi / h, diagonal / h};
}

double ActionNoise::LogDensity(const Action& u, const Action& mean, int dim) const {
  double log_gauss = 0.0;
  for (int k = 0; k < dim; ++k) {
    const double z = (u[k] - mean[k]) / sigma[k];
    log_gauss += -0.5 * z * z - std::log(sigma[k]) - 0.5 * std::log(2.0 * kPi);
  }
  if (lapse == 0.0) return log_gauss;
  double log_uniform = 0.0;
  for (int k = 0; k < dim; ++k) {
    if (u[k] < lapse_lower[k] || u[k] > lapse_upper[k]) return std::log1p(-lapse) + log_gauss;
    log_uniform -= std::log(lapse_upper[k] - lapse_lower[k]);
  }
  const double a = std::log1p(-lapse) + log_gauss, b = std::log(lapse) + log_uniform;
  const double m = std::max(a, b);
  return m + std::log(std::exp(a - m) + std::exp(b - m));
}

Action ActionNoise::Sample(const Action& mean, int dim,
                           std::span<const double> uniforms) const {
  Action u = mean;
  if (lapse > 0.0 && uniforms[0] < lapse) {
    for (int k = 0; k < dim; ++k)
      u[k] = lapse_lower[k] + (lapse_upper[k] - lapse_lower[k]) * uniforms[1 + k];
    return u;
  }
  for (int k = 0; k < dim; ++k) {
    if (sigma[k] == 0.0) continue;
    // Box-Muller on the pair (uniforms[2 + 2k], uniforms[3 + 2k]).
    const double r = std::sqrt(-2.0 * std::log(uniforms[2 + 2 * k]));
    u[k] += sigma[k] * r * std::cos(2.0 * kPi * uniforms[3 + 2 * k]);
  }
  return u;
}

ActionNoise DefaultScoringNoise() {
  ActionNoise noise;
  noise.sigma = {1e-3, 1e-4, 1e-3};
  return noise;
}

}  // namespace glimpse
