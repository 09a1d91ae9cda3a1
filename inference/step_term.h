// One cached step's term, log sum_z O(z | x_t) pi(u_t | x_t, z), computed exactly
// from its candidates' detection probabilities: the listed relevant subsets when they
// provably suffice, else full enumeration; live steps (no table) call the policy.
// Shared by the engine and the exact profile so the two can never disagree.
#pragma once

#include <bit>
#include <cmath>
#include <span>

#include "inference/step_cache.h"
#include "inference/subset_marginal.h"

namespace glimpse::internal {

struct StepView {
  size_t trajectory = 0;
  const CachedStep* step = nullptr;
  std::span<const uint32_t> ids;       // candidate obstacle ids
  const double* table = nullptr;        // null: live step
  std::span<const uint16_t> relevant;  // relevant subsets (tabled steps)
};

template <typename LivePolicy>
LogScaled ExactStepTermScaled(const StepView& view, std::span<const double> q, uint64_t active,
                              LivePolicy&& live) {
  if (active == 0) return {view.step->log_policy_empty, 1.0};
  if (const double* table = view.table) {
    auto log_pi = [table](uint64_t mask) { return table[mask]; };
    // The listed subsets are worth it only when fewer than the 2^|A| to enumerate.
    if (view.relevant.size() < (size_t{1} << CountBits(active))) {
      const LogScaled sparse = SparseLogMarginalScaled(q, active, view.relevant,
                                                       view.step->relevant_floor, log_pi);
      if (!std::isnan(sparse.shift)) return sparse;
    }
    return ExactLogMarginalScaled(q, active, log_pi);
  }
  return ExactLogMarginalScaled(q, active, live);
}

template <typename LivePolicy>
double ExactStepTerm(const StepView& view, std::span<const double> q, uint64_t active,
                     LivePolicy&& live) {
  return ExactStepTermScaled(view, q, active, live).log();
}

}  // namespace glimpse::internal
