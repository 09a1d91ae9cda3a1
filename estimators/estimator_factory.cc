#include <stdexcept>

#include "estimators/bayesian_optimization.h"
#include "estimators/ceres_refinement.h"
#include "estimators/chained_estimator.h"
#include "estimators/cross_entropy_method.h"
#include "estimators/estimator.h"
#include "estimators/profile_estimator.h"

namespace glimpse {

// In a chain the global stage only has to bring the local one near, so CEM (every std
// below 10% of the box) and BO (a trust region of 1e-2) stop early; and Ceres, started
// there, anneals in two stages from a narrower smoothing: the widest only serves a
// start far from the optimum, and the exact sweeps that finish it search a window of
// r_obs and theta_obs around the smooth optimum, widened while the best piece reaches
// its edge.
std::unique_ptr<Estimator> MakeChainStage(const std::string& name, ChainRole role) {
  if (name == "cem") {
    CrossEntropyMethod::Options o;
    if (role == ChainRole::kGlobal) o.tolerance = 1e-1;
    return std::make_unique<CrossEntropyMethod>(o);
  }
  if (name == "profile") return std::make_unique<ProfileEstimator>();
  if (name == "bo") {
    BayesianOptimization::Options o;
    if (role == ChainRole::kGlobal) o.trust_region_min_length = 1e-2;
    return std::make_unique<BayesianOptimization>(o);
  }
  if (name == "ceres") {
    CeresRefinement::Options o;
    if (role == ChainRole::kLocal) {
      o.initial_temperature = 0.005;  // then 0.0005: two stages instead of four
      o.anneal_factor = 10.0;
    }
    return std::make_unique<CeresRefinement>(o);
  }
  return nullptr;
}

// An explicit table, not static self-registration (which silently drops entries
// from static libraries). "a+b" chains two of them.
std::unique_ptr<Estimator> MakeEstimator(const std::string& name) {
  const size_t plus = name.find('+');
  if (plus == std::string::npos) {
    if (auto e = MakeChainStage(name, ChainRole::kAlone)) return e;
  } else if (name.find('+', plus + 1) == std::string::npos) {
    auto first = MakeChainStage(name.substr(0, plus), ChainRole::kGlobal),
         second = MakeChainStage(name.substr(plus + 1), ChainRole::kLocal);
    if (first && second) return std::make_unique<ChainedEstimator>(std::move(first), std::move(second));
  }
  std::string known;
  for (const std::string& k : KnownEstimators()) known += (known.empty() ? "" : ", ") + k;
  throw std::invalid_argument("unknown estimator '" + name + "'; known: " + known +
                              ", or two joined by '+'");
}

std::vector<std::string> KnownEstimators() { return {"cem", "bo", "ceres", "profile"}; }

}  // namespace glimpse
