// Named model parameters and the boxes estimators search in.
//
// Every factor declares the parameters it reads as ParameterSpecs; the engine
// concatenates them (observation space first, then detection), and estimators refer to
// them by name ("r_obs", "theta_obs", "p_obs", or a user model's own names).
#pragma once

#include <string>
#include <vector>

namespace glimpse {

// How the likelihood depends on a parameter, which decides how its uncertainty is
// reported (estimators/uncertainty.h).
enum class ParameterKind {
  kSmooth,     // smoothly (p_obs, a decay length): Wilks's cut, a standard error
  kThreshold,  // it moves an edge of the weight's support (the cone's r_obs and
               // theta_obs): the likelihood is a staircase along it, changing only
               // where an obstacle crosses the edge; the change-point cut, no
               // standard error. Declared by the space, or implied when it gives
               // MembershipThreshold for the parameter.
};

struct ParameterSpec {
  std::string name;
  double lower = 0.0;  // default search bounds; a dataset or a user may narrow them
  double upper = 0.0;
  std::string description;
  ParameterKind kind = ParameterKind::kSmooth;
};

// Index of `name` in `specs`, or -1.
inline int FindParameter(const std::vector<ParameterSpec>& specs, const std::string& name) {
  for (size_t i = 0; i < specs.size(); ++i)
    if (specs[i].name == name) return static_cast<int>(i);
  return -1;
}

}  // namespace glimpse
