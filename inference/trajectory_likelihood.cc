#include "inference/trajectory_likelihood.h"

#include <bit>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "inference/parallel.h"
#include "inference/random_stream.h"
#include "inference/step_term.h"
#include "inference/subset_marginal.h"
#include "models/error_text.h"

namespace glimpse {

bool LikelihoodOptions::IsValid(std::string* why) const {
  if (max_exact_candidates < 0 || max_exact_candidates > 15) {
    *why = "max_exact_candidates = " + std::to_string(max_exact_candidates) +
           "; must be in [0, 15]";
    return false;
  }
  if (monte_carlo_draws < 1 || monte_carlo_draws > (1 << 20)) {
    *why = "monte_carlo_draws = " + std::to_string(monte_carlo_draws) +
           "; must be in [1, 2^20]";
    return false;
  }
  if (threads < 0) {
    *why = "threads = " + std::to_string(threads) + "; must be >= 0";
    return false;
  }
  return true;
}

std::string LikelihoodResult::method() const {
  if (monte_carlo_steps == 0) return "exact enumeration";
  if (exact_steps == 0) return "monte carlo";
  return "mixed: " + std::to_string(exact_steps) + " steps exact, " +
         std::to_string(monte_carlo_steps) + " monte carlo";
}

ActionNoise ResolveScoringNoise(const Dataset& data, const ActionNoise& requested) {
  if (!requested.IsNoiseFree()) return requested;
  // The dataset's own noise, with the default standing in for any entry it left at 0
  // (an entry generated without noise still needs a density to be scored).
  ActionNoise noise = data.info.noise;
  const ActionNoise fallback = DefaultScoringNoise();
  for (int k = 0; k < 3; ++k)
    if (!(noise.sigma[k] > 0.0)) noise.sigma[k] = fallback.sigma[k];
  return noise;
}

TrajectoryLikelihood::TrajectoryLikelihood(std::shared_ptr<const Dataset> data,
                                           AgentModel model, std::vector<double> lower,
                                           std::vector<double> upper,
                                           LikelihoodOptions options)
    : data_(std::move(data)),
      model_(std::move(model)),
      lower_(std::move(lower)),
      upper_(std::move(upper)),
      options_(std::move(options)) {
  std::string why;
  if (!options_.IsValid(&why)) throw std::invalid_argument("likelihood options: " + why);
  if (!data_ || data_->trajectories.empty())
    throw std::invalid_argument("likelihood: the dataset has no trajectories");
  const auto& specs = model_.observation->parameters();
  if (lower_.size() != specs.size() || upper_.size() != specs.size())
    throw std::invalid_argument("likelihood: bounds need one entry per parameter");
  for (size_t i = 0; i < specs.size(); ++i)
    if (!(lower_[i] <= upper_[i]))
      throw std::invalid_argument("likelihood: empty bounds for " + specs[i].name);
  // Each parameter's valid range is an interval, so valid corners make the whole box
  // valid: a point inside it that Evaluate accepts, the profile's sweeps accept too.
  for (const auto* corner : {&lower_, &upper_}) {
    try {
      model_.observation->Bind(*corner);
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument(std::string("likelihood: the box's ") +
                                  (corner == &lower_ ? "lower" : "upper") + " corner: " + e.what());
    }
  }
  scoring_ = ResolveScoringNoise(*data_, options_.scoring_noise);
  internal::StepCacheOptions cache_options;
  cache_options.max_table_candidates = options_.max_exact_candidates;
  cache_options.threads = options_.threads;
  cache_ = internal::BuildStepCache(*data_, model_, scoring_, lower_, upper_, cache_options);
}

TrajectoryLikelihood TrajectoryLikelihood::Restricted(std::vector<double> lower,
                                                      std::vector<double> upper) const {
  const auto& specs = model_.observation->parameters();
  if (lower.size() != specs.size() || upper.size() != specs.size())
    throw std::invalid_argument("likelihood: bounds need one entry per parameter");
  for (size_t i = 0; i < specs.size(); ++i)
    if (!(lower[i] >= lower_[i] && upper[i] <= upper_[i] && lower[i] <= upper[i]))
      throw std::invalid_argument("likelihood: restricted box for " + specs[i].name +
                                  " is not inside the engine's box");
  TrajectoryLikelihood r;
  r.data_ = data_;
  r.model_ = model_;
  r.lower_ = std::move(lower);
  r.upper_ = std::move(upper);
  r.options_ = options_;
  r.scoring_ = scoring_;
  r.cache_ = internal::RestrictStepCache(cache_, model_, r.lower_, r.upper_,
                                         options_.force_monte_carlo);
  return r;
}

void TrajectoryLikelihood::RequireInBox(std::span<const double> params) const {
  const auto& specs = model_.observation->parameters();
  if (params.size() != specs.size())
    throw std::invalid_argument("likelihood: expected " + std::to_string(specs.size()) +
                                " parameters, got " + std::to_string(params.size()));
  for (size_t i = 0; i < specs.size(); ++i)
    if (!(params[i] >= lower_[i] && params[i] <= upper_[i]))
      throw std::invalid_argument(specs[i].name + " = " + ShownNumber(params[i]) +
                                  " is outside the engine's box [" +
                                  std::to_string(lower_[i]) + ", " +
                                  std::to_string(upper_[i]) + "]");
}

LikelihoodResult TrajectoryLikelihood::Evaluate(std::span<const double> params) const {
  RequireInBox(params);
  const auto detection = model_.observation->Bind(params);
  const RandomStream stream(options_.seed, RandomStream::Purpose::kMarginal);
  const size_t n = data_->trajectories.size();

  LikelihoodResult result;
  result.per_trajectory.assign(n, 0.0);
  result.per_trajectory_variance.assign(n, 0.0);
  std::vector<size_t> exact(n, 0), mc(n, 0), bad(n, 0);

  internal::ParallelFor(n, options_.threads, [&](size_t i) {
    const size_t first = cache_.trajectory_begin[i], last = cache_.trajectory_begin[i + 1];
    if (first == last) {
      result.per_trajectory[i] = cache_.constant[i];
      return;
    }
    // One batched call for all candidates of the trajectory (they are contiguous).
    size_t cand = cache_.trajectory_candidates[i], table = cache_.trajectory_tables[i];
    size_t rel = cache_.trajectory_relevant[i];
    const size_t cand_end = i + 1 < n ? cache_.trajectory_candidates[i + 1]
                                      : cache_.candidates.size();
    std::vector<double> q(cand_end - cand);
    detection->Probabilities(
        std::span<const SensedObstacle>(&cache_.candidates[cand], q.size()), q);
    const double* q_next = q.data();
    internal::LogProduct sum;
    sum.Add(cache_.constant[i]);
    double variance = 0.0;
    // Counted in locals and stored once: neighbouring trajectories' slots share cache
    // lines across threads, and a per-step store to them cost a third of the loop.
    size_t n_exact = 0, n_mc = 0, n_bad = 0;
    for (size_t k = first; k < last; ++k) {
      const internal::CachedStep& step = cache_.steps[k];
      const size_t nc = step.num_candidates;
      const std::span<const double> qs(q_next, nc);
      const std::span<const uint32_t> ids(&cache_.candidate_ids[cand], nc);
      const double* step_table = step.tabled() ? &cache_.log_policy[table] : nullptr;
      const std::span<const uint16_t> relevant(cache_.relevant.data() + rel, step.num_relevant);
      q_next += nc;
      cand += nc;
      rel += step.num_relevant;
      if (step.tabled()) table += size_t{1} << nc;

      uint64_t active = 0;
      for (size_t b = 0; b < nc; ++b) active |= uint64_t{qs[b] > 0.0} << b;
      if (active == 0) {
        sum.Add(step.log_policy_empty);  // nothing detectable at these parameters
        ++n_exact;
        continue;
      }

      const bool use_mc = options_.force_monte_carlo ||
                          (!step_table && internal::CountBits(active) > options_.max_exact_candidates);
      auto live = [&](uint64_t mask) {
        return internal::LiveLogPolicy(*data_, model_, scoring_, i, step.step, ids, mask);
      };
      auto table_entry = [step_table](uint64_t mask) { return step_table[mask]; };
      if (!use_mc) {
        const internal::LogScaled term = internal::ExactStepTermScaled(
            {i, &step, ids, step_table, relevant}, qs, active, live);
        ++n_exact;
        if (!std::isfinite(term.shift) || !(term.scale > 0.0 && std::isfinite(term.scale)))
          ++n_bad;
        sum.Add(term);
      } else {
        const auto e = step_table
            ? internal::MonteCarloLogMarginal(qs, ids, active, options_.monte_carlo_draws,
                                              stream, static_cast<uint32_t>(i), step.step,
                                              table_entry)
            : internal::MonteCarloLogMarginal(qs, ids, active, options_.monte_carlo_draws,
                                              stream, static_cast<uint32_t>(i), step.step, live);
        ++n_mc;
        if (!std::isfinite(e.log_value)) ++n_bad;
        sum.Add(e.log_value);
        variance += e.variance;
      }
    }
    result.per_trajectory[i] = sum.log();
    result.per_trajectory_variance[i] = variance;
    exact[i] = n_exact;
    mc[i] = n_mc;
    bad[i] = n_bad;
  });

  double total = 0.0, total_variance = 0.0;
  for (size_t i = 0; i < n; ++i) {
    total += result.per_trajectory[i];
    total_variance += result.per_trajectory_variance[i];
    result.exact_steps += exact[i];
    result.monte_carlo_steps += mc[i];
    result.non_finite_steps += bad[i];
    result.constant_steps += cache_.num_steps[i] -
                             (cache_.trajectory_begin[i + 1] - cache_.trajectory_begin[i]);
  }
  result.log_likelihood = total;
  result.standard_error = std::sqrt(total_variance);
  return result;
}

}  // namespace glimpse
