// Per-dimension min-max normalisation of actions to [-1, 1], the box the diffusion
// sampler clips its clean-sample estimates to.
//
//   a_n = 2 (a - min) / (max - min) - 1,   a = min + (a_n + 1) (max - min) / 2.
// A dimension that never varied in training (max - min below kConstantSpan, e.g. dpsi
// of a body-fixed sensor) normalises to 0 and unnormalises to its constant.
#pragma once

#include <span>
#include <vector>

namespace glimpse {

class ActionNormalizer {
 public:
  static constexpr double kConstantSpan = 1e-9;

  ActionNormalizer() = default;
  ActionNormalizer(std::vector<double> min, std::vector<double> max);

  // The range of `actions`, `dim` values per action. Throws on an empty input.
  static ActionNormalizer Fit(std::span<const float> actions, int dim);

  int dim() const { return static_cast<int>(min_.size()); }
  const std::vector<double>& min() const { return min_; }
  const std::vector<double>& max() const { return max_; }

  // In place over any number of consecutive actions of dim() values each.
  void Normalize(std::span<float> actions) const;
  void Unnormalize(std::span<float> actions) const;

 private:
  std::vector<double> min_, max_;
};

}  // namespace glimpse
