#include "inference/smoothed_likelihood.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "inference/parallel.h"
#include "inference/subset_marginal.h"

namespace glimpse {

SmoothedLikelihood::SmoothedLikelihood(const TrajectoryLikelihood& engine) : engine_(engine) {
  const auto& cache = engine.cache();
  if (cache.live_steps > 0)
    throw std::invalid_argument("smoothed likelihood: steps with more than K candidates; "
                                "raise max_exact_candidates");
  if (!cache.candidates.empty()) {
    std::vector<double> probe(engine.lower()), g(probe.size());
    double q = 0.0;
    if (!engine.model().observation->SmoothProbability(cache.candidates[0], probe, 0.01, &q, g))
      throw std::invalid_argument("smoothed likelihood: the observation space '" +
                                  engine.model().observation->space().name() +
                                  "' has no smooth form");
  }
}

SmoothedValue SmoothedLikelihood::Evaluate(std::span<const double> params, double temperature,
                                           bool per_trajectory) const {
  engine_.RequireInBox(params);
  engine_.model().observation->Bind(params);  // the model's own range (p_obs in [0, 1])
  if (!(temperature > 0.0 && std::isfinite(temperature)))
    throw std::invalid_argument("smoothed likelihood: temperature = " +
                                std::to_string(temperature) + "; must be finite and > 0");
  const auto& cache = engine_.cache();
  const auto& observation = *engine_.model().observation;
  const size_t n_par = params.size(), n_traj = cache.constant.size();
  std::vector<double> values(n_traj);
  std::vector<std::vector<double>> grads(n_traj, std::vector<double>(n_par, 0.0));

  internal::ParallelFor(n_traj, engine_.options().threads, [&](size_t i) {
    double sum = cache.constant[i];
    std::vector<double>& grad = grads[i];
    std::vector<double> q, dq, g(n_par), dlogl, log_q, log_not_q;
    std::vector<int> index;
    size_t cand = cache.trajectory_candidates[i], table = cache.trajectory_tables[i];
    size_t rel = cache.trajectory_relevant[i];
    for (size_t k = cache.trajectory_begin[i]; k < cache.trajectory_begin[i + 1]; ++k) {
      const internal::CachedStep& step = cache.steps[k];
      const size_t nc = step.num_candidates;
      const double* log_pi = &cache.log_policy[table];
      // The active candidates: smooth probability above negligible.
      q.clear(), dq.clear(), index.clear();
      uint64_t active = 0;
      for (size_t b = 0; b < nc; ++b) {
        double qb = 0.0;
        observation.SmoothProbability(cache.candidates[cand + b], params, temperature, &qb, g);
        if (qb < kNegligibleWeight) continue;
        active |= uint64_t{1} << b;
        index.push_back(static_cast<int>(b));
        q.push_back(std::min(qb, 1.0));
        dq.insert(dq.end(), g.begin(), g.end());
      }
      cand += nc;
      table += size_t{1} << nc;
      if (active == 0) {
        sum += step.log_policy_empty;
        rel += step.num_relevant;
        continue;
      }
      // L = sum_s w_s pi_s over the step's relevant subsets when they are fewer and
      // provably dominate (as in SparseLogMarginal), else over all; dL/dq_j = sum_s
      // dw_s/dq_j pi_s. Two ways to sum it, both shifted by a maximum m:
      //  - linear (the common case, every q < 1): e_s = exp(log pi_s - m), m the best
      //    log pi, w_s as a product. Fast, and exact unless L comes out tiny, which
      //    happens only when the best-policy subsets have weights near 0.
      //  - in logs: a_s = log w_s + log pi_s shifted by the largest, so L >= 1 and no
      //    term is clamped. Needed at p_obs = 1: a candidate well inside has q = 1, a
      //    subset leaving it out weight 0, and if that subset had the best log pi the
      //    linear sum's terms fell below exp's range (the value -inf or hundreds of
      //    nats off, the gradient inf x 0). Zero-weight subsets are no terms of L and
      //    are skipped for its gradient too: their weight is 0 only because q rounded
      //    to 1 (the true one is below 2^-53 and unknown), where the value is flat in q
      //    (q cannot exceed 1), and their derivative +-pi_s would overflow. So there
      //    dL/dq_j = sum of the represented terms, w_s pi_s / q_j if j is in s, else
      //    -w_s pi_s / (1 - q_j).
      const size_t na = index.size();
      const std::span<const uint16_t> relevant(cache.relevant.data() + rel, step.num_relevant);
      rel += step.num_relevant;
      const bool sparse = relevant.size() < (size_t{1} << na);
      double log_w_max = 0.0;  // for the dominance test of the relevant subsets
      bool certain = false;
      for (size_t j = 0; j < na; ++j) {
        if (sparse) log_w_max += std::log(std::max(q[j], 1.0 - q[j]));
        certain = certain || q[j] >= 1.0;
      }
      const double omitted = step.relevant_floor + log_w_max + na * 0.6931471805599453;
      double m = -std::numeric_limits<double>::infinity(), L = 0.0;
      // m = the largest key(s) over the subsets summed, then add(s) for each: over the
      // relevant subsets (true when they dominate) or over every subset of `active`.
      auto sum_subsets = [&](bool over_relevant, const auto& key, const auto& add) {
        m = -std::numeric_limits<double>::infinity(), L = 0.0;
        dlogl.assign(na, 0.0);
        if (over_relevant) {
          for (const uint16_t r : relevant)
            if (!(r & ~active)) m = std::max(m, key(r));
          if (!std::isfinite(m)) return false;
          for (const uint16_t r : relevant)
            if (!(r & ~active)) add(r);
          return L > 0.0 && m + std::log(L) >= omitted + internal::kDominance;
        }
        for (uint64_t s = active;; s = (s - 1) & active) {
          m = std::max(m, key(s));
          if (s == 0) break;
        }
        if (!std::isfinite(m)) return true;  // no subset has a finite term: L = 0
        for (uint64_t s = active;; s = (s - 1) & active) {
          add(s);
          if (s == 0) break;
        }
        return true;
      };
      auto log_policy = [&](uint64_t s) { return log_pi[s]; };
      auto add_linear = [&](uint64_t s) {
        const double e = std::exp(std::max(log_pi[s] - m, -745.0));
        double w = 1.0;
        for (size_t j = 0; j < na; ++j) w *= ((s >> index[j]) & 1u) ? q[j] : 1.0 - q[j];
        L += w * e;
        for (size_t j = 0; j < na; ++j) {
          const bool in = (s >> index[j]) & 1u;
          const double factor = in ? q[j] : 1.0 - q[j];
          double rest;
          if (factor > 1e-150) {
            rest = w / factor;
          } else {  // the factor is (nearly) 0: form the product without it
            rest = 1.0;
            for (size_t l = 0; l < na; ++l)
              if (l != j) rest *= ((s >> index[l]) & 1u) ? q[l] : 1.0 - q[l];
          }
          dlogl[j] += (in ? rest : -rest) * e;
        }
      };
      auto log_term = [&](uint64_t s) {  // log w_s + log pi_s; -inf for a zero weight
        double a = log_pi[s];
        for (size_t j = 0; j < na; ++j) a += ((s >> index[j]) & 1u) ? log_q[j] : log_not_q[j];
        return a;
      };
      auto add_in_logs = [&](uint64_t s) {
        const double a = log_term(s);
        if (!(a > -std::numeric_limits<double>::infinity())) return;
        const double e = std::exp(a - m);
        L += e;
        for (size_t j = 0; j < na; ++j)
          dlogl[j] += ((s >> index[j]) & 1u) ? e / q[j] : -e / (1.0 - q[j]);
      };
      if (!certain && !(sparse && sum_subsets(true, log_policy, add_linear)))
        sum_subsets(false, log_policy, add_linear);
      // The linear sum is trusted where its L is far above what the clamp at exp(-745)
      // can add (at most 2^12 terms of 5e-324).
      constexpr double kLinearFloor = 1e-200;
      if (certain || !(L > kLinearFloor)) {
        log_q.resize(na);
        log_not_q.resize(na);
        for (size_t j = 0; j < na; ++j) {
          log_q[j] = std::log(q[j]);
          log_not_q[j] = std::log1p(-q[j]);  // -inf at q = 1
        }
        if (!(sparse && sum_subsets(true, log_term, add_in_logs)))
          sum_subsets(false, log_term, add_in_logs);
        if (!std::isfinite(m)) {  // no subset the weights allow has a finite log pi
          sum += m;
          continue;
        }
      }
      sum += m + std::log(L);
      for (size_t j = 0; j < na; ++j)
        for (size_t p = 0; p < n_par; ++p) grad[p] += dlogl[j] / L * dq[j * n_par + p];
    }
    values[i] = sum;
  });

  SmoothedValue out;
  out.gradient.assign(n_par, 0.0);
  for (size_t i = 0; i < n_traj; ++i) {
    out.value += values[i];
    for (size_t p = 0; p < n_par; ++p) out.gradient[p] += grads[i][p];
  }
  if (per_trajectory) out.per_trajectory = std::move(grads);
  return out;
}

}  // namespace glimpse
