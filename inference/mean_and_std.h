// The mean and population standard deviation that every per-trajectory summary reports
// (evaluation.h, policy_rollout.h), over all values or over those an index predicate
// keeps.
#pragma once

#include <cmath>
#include <cstddef>
#include <span>
#include <utility>

namespace glimpse {

// {mean, population std} of values[i] where keep(i); {NaN, NaN} if none is kept.
template <typename Keep>
std::pair<double, double> MeanAndStd(std::span<const double> values, Keep keep) {
  double sum = 0.0, squares = 0.0;
  size_t n = 0;
  for (size_t i = 0; i < values.size(); ++i) {
    if (!keep(i)) continue;
    sum += values[i];
    ++n;
  }
  if (n == 0) return {std::nan(""), std::nan("")};
  const double mean = sum / n;
  for (size_t i = 0; i < values.size(); ++i)
    if (keep(i)) squares += (values[i] - mean) * (values[i] - mean);
  return {mean, std::sqrt(squares / n)};
}

inline std::pair<double, double> MeanAndStd(std::span<const double> values) {
  return MeanAndStd(values, [](size_t) { return true; });
}

}  // namespace glimpse
