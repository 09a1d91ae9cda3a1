#include <stdexcept>

#include "estimators/cross_entropy_method.h"
#include "estimators/estimator.h"

namespace glimpse {

// An explicit table, not static self-registration (which silently drops entries
// from static libraries).
std::unique_ptr<Estimator> MakeEstimator(const std::string& name) {
  if (name == "cem") return std::make_unique<CrossEntropyMethod>();
  std::string known;
  for (const std::string& k : KnownEstimators()) known += (known.empty() ? "" : ", ") + k;
  throw std::invalid_argument("unknown estimator '" + name + "'; known: " + known);
}

std::vector<std::string> KnownEstimators() { return {"cem"}; }

}  // namespace glimpse
