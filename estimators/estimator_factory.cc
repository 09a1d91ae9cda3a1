#include <stdexcept>

#include "estimators/bayesian_optimization.h"
#include "estimators/ceres_refinement.h"
#include "estimators/chained_estimator.h"
#include "estimators/cross_entropy_method.h"
#include "estimators/estimator.h"
#include "estimators/profile_estimator.h"

namespace glimpse {
namespace {

// `global`: the first stage of a chain only has to bring the local stage near, so it
// stops at a coarser tolerance.
std::unique_ptr<Estimator> MakeSingle(const std::string& name, bool global = false) {
  if (name == "cem") {
    CrossEntropyMethod::Options o;
    if (global) o.tolerance = 1e-2;
    return std::make_unique<CrossEntropyMethod>(o);
  }
  if (name == "profile") return std::make_unique<ProfileEstimator>();
  if (name == "bo") {
    BayesianOptimization::Options o;
    if (global) o.trust_region_min_length = 1e-2;
    return std::make_unique<BayesianOptimization>(o);
  }
  if (name == "ceres") return std::make_unique<CeresRefinement>();
  return nullptr;
}

}  // namespace

// An explicit table, not static self-registration (which silently drops entries
// from static libraries). "a+b" chains two of them.
std::unique_ptr<Estimator> MakeEstimator(const std::string& name) {
  const size_t plus = name.find('+');
  if (plus == std::string::npos) {
    if (auto e = MakeSingle(name)) return e;
  } else if (name.find('+', plus + 1) == std::string::npos) {
    auto first = MakeSingle(name.substr(0, plus), /*global=*/true), second = MakeSingle(name.substr(plus + 1));
    if (first && second) return std::make_unique<ChainedEstimator>(std::move(first), std::move(second));
  }
  std::string known;
  for (const std::string& k : KnownEstimators()) known += (known.empty() ? "" : ", ") + k;
  throw std::invalid_argument("unknown estimator '" + name + "'; known: " + known +
                              ", or two joined by '+'");
}

std::vector<std::string> KnownEstimators() { return {"cem", "bo", "ceres", "profile"}; }

}  // namespace glimpse
