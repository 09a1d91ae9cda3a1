#include "models/diffusion/action_normalizer.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace glimpse {

ActionNormalizer::ActionNormalizer(std::vector<double> min, std::vector<double> max)
    : min_(std::move(min)), max_(std::move(max)) {
  if (min_.size() != max_.size() || min_.empty())
    throw std::invalid_argument("action normaliser: min has " + std::to_string(min_.size()) +
                                " entries and max " + std::to_string(max_.size()) +
                                "; need the same positive number");
  for (size_t d = 0; d < min_.size(); ++d) {
    if (!std::isfinite(min_[d]) || !std::isfinite(max_[d]) || max_[d] < min_[d])
      throw std::invalid_argument("action normaliser: dimension " + std::to_string(d) +
                                  " has min " + std::to_string(min_[d]) + " and max " +
                                  std::to_string(max_[d]));
  }
}

ActionNormalizer ActionNormalizer::Fit(std::span<const float> actions, int dim) {
  if (dim < 1 || actions.empty() || actions.size() % static_cast<size_t>(dim) != 0)
    throw std::invalid_argument("action normaliser: no actions to fit");
  std::vector<double> lo(dim, INFINITY), hi(dim, -INFINITY);
  for (size_t i = 0; i < actions.size(); ++i) {
    const int d = static_cast<int>(i % static_cast<size_t>(dim));
    lo[d] = std::min(lo[d], static_cast<double>(actions[i]));
    hi[d] = std::max(hi[d], static_cast<double>(actions[i]));
  }
  return ActionNormalizer(lo, hi);
}

void ActionNormalizer::Normalize(std::span<float> actions) const {
  const size_t n = min_.size();
  for (size_t i = 0; i < actions.size(); ++i) {
    const size_t d = i % n;
    const double span = max_[d] - min_[d];
    actions[i] = span < kConstantSpan
                     ? 0.0f
                     : static_cast<float>(2.0 * (actions[i] - min_[d]) / span - 1.0);
  }
}

void ActionNormalizer::Unnormalize(std::span<float> actions) const {
  const size_t n = min_.size();
  for (size_t i = 0; i < actions.size(); ++i) {
    const size_t d = i % n;
    const double span = max_[d] - min_[d];
    actions[i] = span < kConstantSpan
                     ? static_cast<float>(min_[d])
                     : static_cast<float>(min_[d] + (actions[i] + 1.0) * 0.5 * span);
  }
}

}  // namespace glimpse
