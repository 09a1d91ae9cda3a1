#include "inference/profile_likelihood.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include "inference/parallel.h"
#include "inference/random_stream.h"
#include "inference/step_term.h"

namespace glimpse {

size_t ProfileCurve::ArgMax() const {
  return static_cast<size_t>(std::max_element(values.begin(), values.end()) - values.begin());
}

std::pair<double, double> ProfileCurve::Piece(size_t k) const {
  return {breakpoints[k], k + 1 < breakpoints.size() ? breakpoints[k + 1] : upper};
}

double ProfileCurve::Best() const {
  const auto [a, b] = Piece(ArgMax());
  return 0.5 * (a + b);
}

std::pair<double, double> ProfileCurve::Interval(double drop) const {
  const double cut = values[ArgMax()] - drop;
  double lo = upper, hi = lower;
  for (size_t k = 0; k < values.size(); ++k) {
    if (values[k] < cut) continue;
    const auto [a, b] = Piece(k);
    lo = std::min(lo, a);
    hi = std::max(hi, b);
  }
  return {lo, hi};
}

bool HasThreshold(const TrajectoryLikelihood& engine, int index,
                  std::span<const double> params) {
  const auto& cands = engine.cache().candidates;
  return !cands.empty() &&
         engine.model().observation->MembershipThreshold(cands[0], index, params).has_value();
}

namespace {

struct Event {
  double at;
  uint32_t step;  // global index into the cache's steps
  uint16_t bit;
};

}  // namespace

ProfileCurve ExactProfile(const TrajectoryLikelihood& engine, std::span<const double> params,
                          int index, double lower, double upper) {
  const auto& specs = engine.model().observation->parameters();
  if (index < 0 || index >= static_cast<int>(specs.size()))
    throw std::invalid_argument("profile: parameter index out of range");
  if (engine.options().force_monte_carlo)
    throw std::invalid_argument("profile: needs the exact marginal (force_monte_carlo is set)");
  if (!(lower < upper) || lower < engine.lower()[index] || upper > engine.upper()[index])
    throw std::invalid_argument("profile: [lower, upper] for " + specs[index].name +
                                " must be non-empty and inside the engine's box");
  // The others as Evaluate checks them: outside the box the cache lacks candidates they
  // detect; the engine refused a box outside the model's range (a p_obs outside [0, 1]
  // would give negative weights).
  if (params.size() != specs.size())
    throw std::invalid_argument("profile: expected " + std::to_string(specs.size()) +
                                " parameters, got " + std::to_string(params.size()));
  std::vector<double> at(params.begin(), params.end());
  at[index] = lower;
  try {
    engine.RequireInBox(at);
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(std::string("profile: ") + e.what());
  }
  const auto& cache = engine.cache();
  const auto& model = engine.model();
  const double p_obs = at.back();
  if (!cache.candidates.empty() && !HasThreshold(engine, index, at))
    throw std::invalid_argument("profile: the observation space has no threshold for " +
                                specs[index].name);

  // Per step: where its candidates, table and relevant subsets start.
  const size_t n_traj = cache.constant.size(), n_steps = cache.steps.size();
  std::vector<uint64_t> cand_at(n_steps), table_at(n_steps), rel_at(n_steps);
  std::vector<uint32_t> traj_of(n_steps);
  for (size_t i = 0; i < n_traj; ++i) {
    uint64_t c = cache.trajectory_candidates[i], t = cache.trajectory_tables[i],
             r = cache.trajectory_relevant[i];
    for (size_t k = cache.trajectory_begin[i]; k < cache.trajectory_begin[i + 1]; ++k) {
      cand_at[k] = c, table_at[k] = t, rel_at[k] = r, traj_of[k] = static_cast<uint32_t>(i);
      c += cache.steps[k].num_candidates;
      r += cache.steps[k].num_relevant;
      if (cache.steps[k].tabled()) t += uint64_t{1} << cache.steps[k].num_candidates;
    }
  }

  // Thresholds of every candidate; the active set at `lower`; events inside the range.
  std::vector<uint64_t> active(n_steps, 0);
  std::vector<std::vector<Event>> local(n_traj);
  internal::ParallelFor(n_traj, engine.options().threads, [&](size_t i) {
    for (size_t k = cache.trajectory_begin[i]; k < cache.trajectory_begin[i + 1]; ++k) {
      for (uint16_t b = 0; b < cache.steps[k].num_candidates; ++b) {
        const double tau =
            *model.observation->MembershipThreshold(cache.candidates[cand_at[k] + b], index, at);
        if (tau <= lower) active[k] |= uint64_t{1} << b;
        else if (tau <= upper) local[i].push_back({tau, static_cast<uint32_t>(k), b});
      }
    }
  });
  std::vector<Event> events;
  for (auto& l : local) events.insert(events.end(), l.begin(), l.end());
  std::sort(events.begin(), events.end(), [](const Event& a, const Event& b) {
    return a.at < b.at || (a.at == b.at && (a.step < b.step || (a.step == b.step && a.bit < b.bit)));
  });

  const Dataset& data = engine.data();
  const ActionNoise& scoring = engine.scoring_noise();
  const LikelihoodOptions& options = engine.options();
  const RandomStream stream(options.seed, RandomStream::Purpose::kMarginal);
  // The term of step k with its current active set, as Evaluate computes it: every
  // member has q = p_obs (none is active when p_obs = 0), and a live step with more
  // than K active candidates is Monte Carlo with Evaluate's draws (addressed by
  // trajectory, step, draw and obstacle), so the curve is Evaluate's value at every
  // point, and the term is still constant between crossings.
  const std::vector<double> q(std::max(cache.max_candidates, 1), p_obs);
  auto term = [&](size_t k) {
    const internal::CachedStep& step = cache.steps[k];
    const size_t nc = step.num_candidates, i = traj_of[k];
    const std::span<const uint32_t> ids(&cache.candidate_ids[cand_at[k]], nc);
    const std::span<const double> qs(q.data(), nc);
    const uint64_t a = p_obs > 0.0 ? active[k] : 0;
    auto live = [&](uint64_t mask) {
      return internal::LiveLogPolicy(data, model, scoring, i, step.step, ids, mask);
    };
    if (!step.tabled() && internal::CountBits(a) > options.max_exact_candidates)
      return internal::MonteCarloLogMarginal(qs, ids, a, options.monte_carlo_draws, stream,
                                             static_cast<uint32_t>(i), step.step, live)
          .log_value;
    const internal::StepView view{i, &step, ids,
                                  step.tabled() ? &cache.log_policy[table_at[k]] : nullptr,
                                  {cache.relevant.data() + rel_at[k], step.num_relevant}};
    return internal::ExactStepTerm(view, qs, a, live);
  };

  std::vector<double> terms(n_steps);
  internal::ParallelFor(n_traj, engine.options().threads, [&](size_t i) {
    for (size_t k = cache.trajectory_begin[i]; k < cache.trajectory_begin[i + 1]; ++k)
      terms[k] = term(k);
  });
  // The running sum keeps its finite terms apart from the counts of -inf and NaN ones:
  // replacing a -inf term by subtraction (-inf - -inf) would turn every later piece NaN.
  struct RunningSum {
    long double finite = 0.0L;
    long minus_inf = 0, nan = 0;
    void Add(double t, int sign) {
      if (std::isnan(t)) nan += sign;
      else if (t == -std::numeric_limits<double>::infinity()) minus_inf += sign;
      else finite += sign * static_cast<long double>(t);
    }
    // Where both are finite, in one step as before (the same rounding, the same bits).
    void Replace(double old_term, double new_term) {
      if (std::isfinite(old_term) && std::isfinite(new_term)) {
        finite += static_cast<long double>(new_term) - old_term;
      } else {
        Add(old_term, -1);
        Add(new_term, +1);
      }
    }
    double Value() const {
      if (nan > 0) return std::numeric_limits<double>::quiet_NaN();
      if (minus_inf > 0) return -std::numeric_limits<double>::infinity();
      return static_cast<double>(finite);
    }
  } total;
  for (double c : cache.constant) total.Add(c, +1);
  for (double t : terms) total.Add(t, +1);

  ProfileCurve curve;
  curve.parameter = specs[index].name;
  curve.lower = lower;
  curve.upper = upper;
  curve.breakpoints.push_back(lower);
  curve.values.push_back(total.Value());
  for (size_t e = 0; e < events.size();) {
    const double value = events[e].at;
    for (; e < events.size() && events[e].at == value; ++e) {
      const size_t k = events[e].step;
      active[k] |= uint64_t{1} << events[e].bit;
      const double updated = term(k);
      total.Replace(terms[k], updated);
      terms[k] = updated;
    }
    if (value == lower) {
      curve.values.back() = total.Value();
    } else {
      curve.breakpoints.push_back(value);
      curve.values.push_back(total.Value());
    }
  }
  return curve;
}

ProfileCurve ExactProfileAround(const TrajectoryLikelihood& engine,
                                std::span<const double> params, int index, double lower,
                                double upper, double half_width, int* sweeps) {
  if (index < 0 || static_cast<size_t>(index) >= params.size())
    throw std::invalid_argument("profile: parameter index out of range");
  const double x = params[index];
  for (double w = half_width;; w *= 2.0) {
    const double a = std::max(lower, x - w), b = std::min(upper, x + w);
    ProfileCurve c = ExactProfile(engine, params, index, a, b);
    if (sweeps != nullptr) ++*sweeps;
    const auto [piece_lo, piece_hi] = c.Piece(c.ArgMax());
    const bool cut = (piece_lo <= a && a > lower) || (piece_hi >= b && b < upper);
    if (!cut || (a == lower && b == upper)) return c;
  }
}

}  // namespace glimpse
