#include "inference/step_cache.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <stdexcept>
#include <string>

#include "inference/parallel.h"
#include "inference/step_term.h"

namespace glimpse::internal {
namespace {

struct LocalCache {
  std::vector<CachedStep> steps;
  std::vector<SensedObstacle> candidates;
  std::vector<uint32_t> ids;
  std::vector<double> tables;
  std::vector<uint16_t> relevant;
  double constant = 0.0;
  int max_candidates = 0;
  size_t live = 0;
};

std::string Where(size_t trajectory, size_t step) {
  return "trajectory " + std::to_string(trajectory) + " step " + std::to_string(step);
}

// log pi(u | mean) with the Gaussian constants hoisted out of the table loops.
class Scorer {
 public:
  Scorer(const ActionNoise& noise, int dim) : noise_(noise), dim_(dim) {
    for (int k = 0; k < dim; ++k) {
      inverse_sigma_[k] = 1.0 / noise.sigma[k];
      log_normaliser_ -= std::log(noise.sigma[k]) + 0.5 * std::log(2.0 * kPi);
    }
  }
  double operator()(const Action& u, const Action& mean) const {
    if (noise_.lapse > 0.0) return noise_.LogDensity(u, mean, dim_);
    double q = 0.0;
    for (int k = 0; k < dim_; ++k) {
      const double z = (u[k] - mean[k]) * inverse_sigma_[k];
      q += z * z;
    }
    return log_normaliser_ - 0.5 * q;
  }

 private:
  const ActionNoise& noise_;
  int dim_;
  double inverse_sigma_[3] = {0, 0, 0};
  double log_normaliser_ = 0.0;
};

double LogPolicyOf(const AgentModel& model, const Scorer& score, const AgentState& x,
                   const Action& u, const PolicyContext& context,
                   std::span<const DetectedObstacle> detected) {
  return score(u, model.policy->Act(x, context, detected));
}

}  // namespace

size_t StepCache::memory_bytes() const {
  return steps.size() * sizeof(CachedStep) + candidates.size() * sizeof(SensedObstacle) +
         candidate_ids.size() * sizeof(uint32_t) + log_policy.size() * sizeof(double) +
         relevant.size() * sizeof(uint16_t);
}

StepCache BuildStepCache(const Dataset& data, const AgentModel& model,
                         const ActionNoise& scoring, std::span<const double> lower,
                         std::span<const double> upper, const StepCacheOptions& options) {
  // Every action below is recovered through model.dynamics: states that moved otherwise
  // (a learned policy's displacements) would be scored as controls they never were.
  if (data.info.dynamics != model.dynamics->name())
    throw std::invalid_argument("dataset field 'dynamics' is '" + data.info.dynamics +
                                "'; the model recovers actions through '" +
                                model.dynamics->name() + "' dynamics and cannot score it");
  std::string why;
  if (!scoring.IsValidForScoring(model.dynamics->action_dim(), &why))
    throw std::invalid_argument("scoring noise: " + why);
  const int K = options.max_table_candidates;
  if (K < 0 || K > 15) throw std::invalid_argument("max_exact_candidates must be in [0, 15]");

  const Scorer score(scoring, model.dynamics->action_dim());
  const double reach = model.observation->Reach(upper);
  std::vector<LocalCache> local(data.trajectories.size());
  ParallelFor(data.trajectories.size(), options.threads, [&](size_t i) {
    const Trajectory& traj = data.trajectories[i];
    LocalCache& out = local[i];
    std::vector<DetectedObstacle> all, detected;
    std::vector<uint16_t> relevant;
    for (size_t t = 0; t + 1 < traj.states.size(); ++t) {
      const AgentState& x = traj.states[t];
      const Action u = model.dynamics->RecoverAction(x, traj.states[t + 1], data.info.h);
      if (!x.position.allFinite() || !std::isfinite(x.phi) || !std::isfinite(x.psi) ||
          !u.allFinite())
        throw std::invalid_argument(Where(i, t) + ": non-finite state or action");
      const PolicyContext context{traj.world.goal, t * data.info.h};
      CachedStep step;
      step.step = static_cast<uint32_t>(t);
      all.clear();
      const LocalFrame frame(x.position, x.psi);
      for (size_t k = 0; k < traj.world.obstacles.size(); ++k) {
        const Obstacle& o = traj.world.obstacles[k];
        const Vec2 c = o.CentreAt(context.time);
        // Beyond the reach with a margin for the single-precision sensed geometry
        // (relative error ~1e-7) that MayDetect decides on.
        const double far = (reach + o.radius()) * (1.0 + 1e-6) + 1e-6;
        if ((c - x.position).squaredNorm() > far * far) continue;
        const Vec2 local_c = frame(c);
        const SensedObstacle sensed = MakeSensedObstacle(local_c.x(), local_c.y(), o.radius());
        if (!model.observation->MayDetect(sensed, lower, upper)) continue;
        out.candidates.push_back(sensed);
        out.ids.push_back(static_cast<uint32_t>(k));
        all.push_back({c, o.radius()});
      }
      if (all.size() > kMaxStepCandidates)
        throw std::invalid_argument(
            Where(i, t) + ": " + std::to_string(all.size()) +
            " candidate obstacles, more than the " + std::to_string(kMaxStepCandidates) +
            " a step's detection masks hold; narrow the search box so that fewer "
            "obstacles are detectable");
      step.num_candidates = static_cast<uint16_t>(all.size());
      // A NaN density (a policy that acts NaN) is refused here, where it can be named:
      // in a table it would leave the step without relevant subsets, so untabled, and
      // every later step of the trajectory read at the wrong offsets.
      auto log_policy = [&](std::span<const DetectedObstacle> seen) {
        const double v = LogPolicyOf(model, score, x, u, context, seen);
        if (std::isnan(v))
          throw std::invalid_argument(Where(i, t) + ": the policy '" + model.policy->name() +
                                      "' gives a NaN action density (a NaN action?) with " +
                                      std::to_string(seen.size()) + " obstacles detected");
        return v;
      };
      if (all.empty()) {
        out.constant += log_policy({});
        continue;
      }
      out.max_candidates = std::max<int>(out.max_candidates, static_cast<int>(all.size()));
      step.log_policy_empty = log_policy({});
      if (static_cast<int>(all.size()) <= K) {
        const size_t begin = out.tables.size();
        const uint64_t subsets = uint64_t{1} << all.size();
        for (uint64_t mask = 0; mask < subsets; ++mask) {
          detected.clear();
          for (size_t b = 0; b < all.size(); ++b)
            if ((mask >> b) & 1u) detected.push_back(all[b]);
          out.tables.push_back(log_policy(detected));
        }
        const double* table = &out.tables[begin];
        const double best = *std::max_element(table, table + subsets);
        step.relevant_floor = best - kRelevantWindow;
        relevant.clear();
        for (uint64_t mask = 0; mask < subsets; ++mask)
          if (table[mask] >= step.relevant_floor) relevant.push_back(static_cast<uint16_t>(mask));
        std::stable_sort(relevant.begin(), relevant.end(),
                         [table](uint16_t a, uint16_t b) { return table[a] > table[b]; });
        step.num_relevant = static_cast<uint16_t>(relevant.size());
        out.relevant.insert(out.relevant.end(), relevant.begin(), relevant.end());
      } else {
        ++out.live;
      }
      out.steps.push_back(step);
    }
  });

  // Offsets first, then every array sized once and filled in parallel: growing them
  // trajectory by trajectory copied the ~170 MB cache of a 500-trajectory dataset
  // several times over and faulted in every copy, a third of the set-up.
  StepCache cache;
  const size_t n = local.size();
  cache.trajectory_begin.assign(n + 1, 0);
  cache.trajectory_candidates.assign(n, 0);
  cache.trajectory_tables.assign(n, 0);
  cache.trajectory_relevant.assign(n, 0);
  size_t steps = 0, candidates = 0, tables = 0, relevant = 0;
  for (size_t i = 0; i < n; ++i) {
    const LocalCache& l = local[i];
    cache.trajectory_begin[i] = steps;
    cache.trajectory_candidates[i] = candidates;
    cache.trajectory_tables[i] = tables;
    cache.trajectory_relevant[i] = relevant;
    steps += l.steps.size();
    candidates += l.candidates.size();
    tables += l.tables.size();
    relevant += l.relevant.size();
    cache.constant.push_back(l.constant);
    // A trajectory of one state (or none) has no action to score.
    const size_t states = data.trajectories[i].states.size();
    cache.num_steps.push_back(states > 0 ? states - 1 : 0);
    cache.max_candidates = std::max(cache.max_candidates, l.max_candidates);
    cache.live_steps += l.live;
  }
  cache.trajectory_begin[n] = steps;
  cache.steps.resize(steps);
  cache.candidates.resize(candidates);
  cache.candidate_ids.resize(candidates);
  cache.log_policy.resize(tables);
  cache.relevant.resize(relevant);
  ParallelFor(n, options.threads, [&](size_t i) {
    LocalCache& l = local[i];
    std::copy(l.steps.begin(), l.steps.end(), cache.steps.begin() + cache.trajectory_begin[i]);
    std::copy(l.candidates.begin(), l.candidates.end(),
              cache.candidates.begin() + cache.trajectory_candidates[i]);
    std::copy(l.ids.begin(), l.ids.end(), cache.candidate_ids.begin() + cache.trajectory_candidates[i]);
    std::copy(l.tables.begin(), l.tables.end(), cache.log_policy.begin() + cache.trajectory_tables[i]);
    std::copy(l.relevant.begin(), l.relevant.end(),
              cache.relevant.begin() + cache.trajectory_relevant[i]);
    l = LocalCache();  // release as we go
  });
  return cache;
}

StepCache RestrictStepCache(const StepCache& cache, const AgentModel& model,
                            std::span<const double> lower, std::span<const double> upper,
                            bool monte_carlo) {
  StepCache out;
  out.constant = cache.constant;
  out.num_steps = cache.num_steps;
  out.steps.reserve(cache.steps.size());
  out.trajectory_begin.push_back(0);
  const size_t n = cache.constant.size();
  for (size_t i = 0; i < n; ++i) {
    out.trajectory_candidates.push_back(out.candidates.size());
    out.trajectory_tables.push_back(out.log_policy.size());
    out.trajectory_relevant.push_back(out.relevant.size());
    size_t cand = cache.trajectory_candidates[i], table = cache.trajectory_tables[i];
    size_t rel = cache.trajectory_relevant[i];
    for (size_t k = cache.trajectory_begin[i]; k < cache.trajectory_begin[i + 1]; ++k) {
      CachedStep step = cache.steps[k];
      const size_t nc = step.num_candidates;
      uint64_t kept = 0;
      for (size_t b = 0; b < nc; ++b) {
        if (!model.observation->MayDetect(cache.candidates[cand + b], lower, upper)) continue;
        kept |= uint64_t{1} << b;
        out.candidates.push_back(cache.candidates[cand + b]);
        out.candidate_ids.push_back(cache.candidate_ids[cand + b]);
      }
      const int n_kept = std::popcount(kept);
      // Under forced Monte Carlo the full engine draws such a step's term (its value
      // and variance) at every evaluation: folding the exact term would differ.
      bool constant = !monte_carlo && n_kept > 0 && step.tabled();
      for (size_t b = 0; constant && b < nc; ++b)
        constant = !((kept >> b) & 1u) ||
                   model.observation->ConstantProbability(cache.candidates[cand + b], lower, upper);
      const size_t old_table = table, old_rel = rel;
      if (step.tabled()) table += size_t{1} << nc;
      rel += step.num_relevant;
      cand += nc;
      if (n_kept == 0) {  // constant inside the smaller box
        out.constant[i] += step.log_policy_empty;
        continue;
      }
      if (step.tabled()) {
        // Entry j of the new table is the old entry at the kept bits spread out.
        for (uint64_t j = 0; j < (uint64_t{1} << n_kept); ++j) {
          uint64_t mask = 0, bits = kept;
          for (int b = 0; bits; ++b, bits &= bits - 1)
            if ((j >> b) & 1u) mask |= bits & -bits;
          out.log_policy.push_back(cache.log_policy[old_table + mask]);
        }
        // Relevant subsets that use only kept candidates, compressed to the new bits;
        // the floor stays, so the exactness condition keeps its meaning.
        uint16_t count = 0;
        for (size_t r = old_rel; r < old_rel + step.num_relevant; ++r) {
          const uint64_t mask = cache.relevant[r];
          if (mask & ~kept) continue;
          uint64_t packed = 0, bits = kept;
          for (int b = 0; bits; ++b, bits &= bits - 1)
            if (mask & bits & -bits) packed |= uint64_t{1} << b;
          out.relevant.push_back(static_cast<uint16_t>(packed));
          ++count;
        }
        if (count == 0) {  // none survives: list {}, which is below the floor, so the
                           // engine always enumerates this step in full
          out.relevant.push_back(0);
          count = 1;
        }
        step.num_relevant = count;
      } else {
        out.live_steps += 1;
      }
      step.num_candidates = static_cast<uint16_t>(n_kept);
      if (constant) {
        // Every kept candidate is detected with the same p_obs all over the box: the
        // step's exact term is one number. Compute it, fold it in, drop the step.
        const size_t c0 = out.candidates.size() - n_kept, t0 = out.log_policy.size() - (size_t{1} << n_kept),
                     r0 = out.relevant.size() - step.num_relevant;
        const std::vector<double> q(n_kept, upper.back());
        const StepView view{i, &step, {out.candidate_ids.data() + c0, size_t(n_kept)},
                            out.log_policy.data() + t0, {out.relevant.data() + r0, step.num_relevant}};
        const uint64_t all = (uint64_t{1} << n_kept) - 1;
        out.constant[i] += ExactStepTerm(view, q, all, [](uint64_t) { return 0.0; });
        out.candidates.resize(c0);
        out.candidate_ids.resize(c0);
        out.log_policy.resize(t0);
        out.relevant.resize(r0);
        continue;
      }
      out.max_candidates = std::max(out.max_candidates, n_kept);
      out.steps.push_back(step);
    }
    out.trajectory_begin.push_back(out.steps.size());
  }
  return out;
}

double LiveLogPolicy(const Dataset& data, const AgentModel& model, const ActionNoise& scoring,
                     size_t trajectory, uint32_t step,
                     std::span<const uint32_t> candidate_ids, uint64_t mask) {
  const Trajectory& traj = data.trajectories[trajectory];
  const AgentState& x = traj.states[step];
  const Action u = model.dynamics->RecoverAction(x, traj.states[step + 1], data.info.h);
  const PolicyContext context{traj.world.goal, step * data.info.h};
  std::vector<DetectedObstacle> detected;
  for (size_t b = 0; b < candidate_ids.size(); ++b) {
    if (!((mask >> b) & 1u)) continue;
    const Obstacle& o = traj.world.obstacles[candidate_ids[b]];
    detected.push_back({o.CentreAt(context.time), o.radius()});
  }
  return LogPolicyOf(model, Scorer(scoring, model.dynamics->action_dim()), x, u, context,
                     detected);
}

}  // namespace glimpse::internal
