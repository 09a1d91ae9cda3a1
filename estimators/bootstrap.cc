#include "estimators/bootstrap.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <map>
#include <sstream>
#include <stdexcept>

#include "inference/random_stream.h"

namespace glimpse {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
// The bootstrap's address (the "trajectory" field) in the kEstimator stream, apart
// from CEM's small iteration numbers and the GP's and BO's streams.
constexpr uint32_t kBootstrapStream = 0x42530001u;  // "BS" 1
// Diagonal polls grow as 3^k; past this many parameters only the axes are polled.
constexpr size_t kMaxDiagonalDimension = 4;

using LatticePoint = std::vector<int64_t>;

// Poll directions: the axes first (+e_1, -e_1, +e_2, ...), then, for few parameters,
// every diagonal of {-1, 0, 1}^k, which follow the ridge that couples r_obs and
// theta_obs at the cone's corner where axis polls stall.
std::vector<LatticePoint> PollDirections(size_t k) {
  std::vector<LatticePoint> directions;
  for (size_t a = 0; a < k; ++a)
    for (int64_t sign : {1, -1}) {
      LatticePoint d(k, 0);
      d[a] = sign;
      directions.push_back(d);
    }
  if (k < 2 || k > kMaxDiagonalDimension) return directions;
  size_t total = 1;
  for (size_t a = 0; a < k; ++a) total *= 3;
  for (size_t code = 0; code < total; ++code) {
    LatticePoint d(k);
    size_t c = code, nonzero = 0;
    for (size_t a = 0; a < k; ++a, c /= 3) {
      d[a] = static_cast<int64_t>(c % 3) - 1;
      nonzero += d[a] != 0;
    }
    if (nonzero >= 2) directions.push_back(d);
  }
  return directions;
}

// Per-trajectory terms at lattice points, each computed once by the engine.
class TermCache {
 public:
  TermCache(const TrajectoryLikelihood& engine, const std::vector<double>& estimate,
            const std::vector<int>& estimated, std::vector<double> unit)
      : engine_(engine),
        estimate_(estimate),
        estimated_(estimated),
        unit_(std::move(unit)) {}

  std::vector<double> Params(const LatticePoint& m) const {
    std::vector<double> p = estimate_;
    for (size_t k = 0; k < m.size(); ++k)
      p[estimated_[k]] = estimate_[estimated_[k]] + static_cast<double>(m[k]) * unit_[k];
    return p;
  }

  bool Inside(const LatticePoint& m) const {
    const std::vector<double> p = Params(m);
    for (int i : estimated_)
      if (!(p[i] >= engine_.lower()[i] && p[i] <= engine_.upper()[i])) return false;
    return true;
  }

  const std::vector<double>& Terms(const LatticePoint& m) {
    auto it = terms_.find(m);
    if (it == terms_.end())
      it = terms_.emplace(m, engine_.Evaluate(Params(m)).per_trajectory).first;
    return it->second;
  }

  int size() const { return static_cast<int>(terms_.size()); }

 private:
  const TrajectoryLikelihood& engine_;
  const std::vector<double>& estimate_;
  const std::vector<int>& estimated_;
  const std::vector<double> unit_;
  std::map<LatticePoint, std::vector<double>> terms_;
};

struct ReplicateOutcome {
  LatticePoint point;
  double best = 0.0;  // the weighted log-likelihood there
  int evaluations = 0;
  bool budget_hit = false;
};

// One replicate: the pattern search from the estimate (lattice point 0) with weights
// `w`, then the centring on the flat piece it stopped on.
ReplicateOutcome SearchReplicate(TermCache& cache,
                                 const std::vector<LatticePoint>& directions,
                                 const std::vector<int>& w, int64_t coarsest,
                                 int max_evaluations) {
  ReplicateOutcome r;
  auto value = [&](const LatticePoint& c) {
    ++r.evaluations;
    return WeightedLogLikelihood(cache.Terms(c), w);
  };
  const size_t dim = directions.front().size();
  LatticePoint m(dim, 0);
  double best = value(m);
  for (int64_t step = coarsest; step >= 1;) {
    bool moved = false;
    // Diagonals at the finest step only: there they free a search stalled on a ridge,
    // at coarser steps they mostly add points no other replicate shares.
    const size_t polls = step > 1 ? 2 * dim : directions.size();
    for (size_t j = 0; j < polls; ++j) {
      const LatticePoint& d = directions[j];
      if (r.evaluations >= max_evaluations) break;
      LatticePoint c = m;
      for (size_t k = 0; k < dim; ++k) c[k] += step * d[k];
      if (!cache.Inside(c)) continue;
      const double v = value(c);
      if (v > best) {  // strict: a flat piece never moves the search
        best = v, m = std::move(c), moved = true;
        break;
      }
    }
    if (r.evaluations >= max_evaluations) {
      r.budget_hit = true;
      break;
    }
    if (!moved) step /= 2;
  }
  // The cone's likelihood is flat on pieces, and the search stops anywhere on the
  // best one: move to its middle along each axis, the convention of the exact
  // profile's estimate, or every replicate would stay at the estimate.
  for (size_t k = 0; k < dim; ++k) {
    int64_t extent[2] = {0, 0};
    for (int side = 0; side < 2; ++side) {
      const int64_t sign = side == 0 ? 1 : -1;
      auto on_piece = [&](int64_t a) {
        LatticePoint c = m;
        c[k] += sign * a;
        return cache.Inside(c) && value(c) == best;
      };
      int64_t in = 0, out = 1;  // on the piece at `in`, not at `out`
      while (on_piece(out)) in = out, out *= 2;
      while (out - in > 1) {
        const int64_t mid = in + (out - in) / 2;
        (on_piece(mid) ? in : out) = mid;
      }
      extent[side] = in;
    }
    m[k] += (extent[0] - extent[1]) / 2;
  }
  r.point = std::move(m);
  r.best = best;
  return r;
}

// R's type 7: linear interpolation between the order statistics of sorted `x`.
double Percentile(const std::vector<double>& sorted, double p) {
  const double h = p * static_cast<double>(sorted.size() - 1);
  const size_t lo = static_cast<size_t>(std::floor(h));
  if (lo + 1 >= sorted.size()) return sorted.back();
  return sorted[lo] + (h - static_cast<double>(lo)) * (sorted[lo + 1] - sorted[lo]);
}

}  // namespace

bool BootstrapOptions::IsValid(std::string* why) const {
  auto fail = [why](const std::string& m) { return *why = m, false; };
  if (replicates < 2)
    return fail("replicates = " + std::to_string(replicates) + "; must be >= 2");
  if (max_evaluations < 1)
    return fail("max_evaluations = " + std::to_string(max_evaluations) +
                "; must be >= 1");
  if (refinements < 0 || refinements > 40)
    return fail("refinements = " + std::to_string(refinements) + "; must be in [0, 40]");
  if (!(box_steps >= 1.0))
    return fail("box_steps = " + std::to_string(box_steps) + "; must be >= 1");
  if (!(level > 0.0 && level < 1.0))
    return fail("level = " + std::to_string(level) + "; must be in (0, 1)");
  return true;
}

std::string BootstrapResult::BriefReport() const {
  std::ostringstream s;
  s << "bootstrap: " << replicates << " replicates, seed " << seed << ", "
    << engine_evaluations << " engine evaluations, " << objective_evaluations
    << " weighted sums, " << wall_seconds << " s";
  if (budget_exhausted > 0)
    s << "; " << budget_exhausted << " stopped by max_evaluations";
  if (at_box_edge > 0) s << "; " << at_box_edge << " ended on the search box's edge";
  if (full_data_gain > 0.0)
    s << "; the full-data search gains " << full_data_gain
      << " nats near the estimate, which is not a local maximum (refine it, e.g. with "
         "the profile estimator)";
  return s.str();
}

std::vector<int> BootstrapWeights(uint64_t seed, int replicate, size_t trajectories) {
  const RandomStream rng(seed, RandomStream::Purpose::kEstimator);
  std::vector<int> w(trajectories, 0);
  for (size_t k = 0; k < trajectories; ++k) {
    const double u = rng.Uniform(kBootstrapStream, static_cast<uint32_t>(replicate),
                                 static_cast<uint32_t>(k));
    const size_t i = std::min(trajectories - 1,
                              static_cast<size_t>(u * static_cast<double>(trajectories)));
    ++w[i];
  }
  return w;
}

double WeightedLogLikelihood(std::span<const double> per_trajectory,
                             std::span<const int> weights) {
  double sum = 0.0;
  for (size_t i = 0; i < per_trajectory.size(); ++i) {
    if (weights[i] == 0) continue;
    if (!std::isfinite(per_trajectory[i])) return -kInf;
    sum += weights[i] * per_trajectory[i];
  }
  return sum;
}

BootstrapResult BootstrapIntervals(const TrajectoryLikelihood& engine,
                                   const std::vector<double>& estimate,
                                   const std::vector<int>& estimated,
                                   const std::vector<double>& lower,
                                   const std::vector<double>& upper,
                                   const std::vector<double>& initial_steps,
                                   const BootstrapOptions& options) {
  const auto t0 = std::chrono::steady_clock::now();
  std::string why;
  if (!options.IsValid(&why)) throw std::invalid_argument("bootstrap: " + why);
  const size_t dim = estimated.size(), n = estimate.size();
  if (dim == 0) throw std::invalid_argument("bootstrap: no parameter is estimated");
  if (initial_steps.size() != dim || lower.size() != n || upper.size() != n ||
      engine.lower().size() != n)
    throw std::invalid_argument(
        "bootstrap: initial_steps, lower and upper must match the "
        "estimated and model parameters");
  for (size_t k = 0; k < dim; ++k) {
    if (!(std::isfinite(initial_steps[k]) && initial_steps[k] > 0.0)) {
      std::ostringstream s;
      s << "bootstrap: initial_steps[" << k << "] = " << initial_steps[k]
        << "; must be > 0";
      throw std::invalid_argument(s.str());
    }
  }

  // The search box, inside the bounds and the engine's box; the restricted engine
  // evaluates only what can change inside it.
  std::vector<double> lo = estimate, hi = estimate;
  for (size_t k = 0; k < dim; ++k) {
    const int i = estimated[k];
    const double half = options.box_steps * initial_steps[k];
    lo[i] = std::max({lower[i], engine.lower()[i], estimate[i] - half});
    hi[i] = std::min({upper[i], engine.upper()[i], estimate[i] + half});
    if (!(estimate[i] >= lo[i] && estimate[i] <= hi[i])) {
      std::ostringstream s;
      s << "bootstrap: the estimate of parameter " << i << " = " << estimate[i]
        << " is outside its bounds [" << lower[i] << ", " << upper[i] << "]";
      throw std::invalid_argument(s.str());
    }
  }
  const TrajectoryLikelihood local = engine.Restricted(lo, hi);

  const int64_t coarsest = int64_t{1} << options.refinements;  // lattice units per step
  std::vector<double> unit(dim);
  for (size_t k = 0; k < dim; ++k)
    unit[k] = initial_steps[k] / static_cast<double>(coarsest);
  TermCache cache(local, estimate, estimated, unit);
  const std::vector<LatticePoint> directions = PollDirections(dim);
  const size_t trajectories = engine.data().trajectories.size();

  BootstrapResult result;
  result.replicates = options.replicates;
  result.seed = options.seed;
  // The full data (unit weights) first: the search's own maximum near the estimate,
  // which tells whether the estimate was one.
  const ReplicateOutcome full =
      SearchReplicate(cache, directions, std::vector<int>(trajectories, 1), coarsest,
                      options.max_evaluations);
  result.full_data_gain =
      full.best - WeightedLogLikelihood(cache.Terms(LatticePoint(dim, 0)),
                                        std::vector<int>(trajectories, 1));
  for (size_t k = 0; k < dim; ++k)
    result.full_data_maximum.push_back(cache.Params(full.point)[estimated[k]]);
  for (int b = 0; b < options.replicates; ++b) {
    const ReplicateOutcome r = SearchReplicate(
        cache, directions, BootstrapWeights(options.seed, b, trajectories), coarsest,
        options.max_evaluations);
    if (r.budget_hit) ++result.budget_exhausted;
    result.objective_evaluations += r.evaluations;
    const std::vector<double> p = cache.Params(r.point);
    std::vector<double> point(dim);
    bool edge = false;
    for (size_t k = 0; k < dim; ++k) {
      const int i = estimated[k];
      point[k] = p[i];
      // On an edge of the box that cut the bounds: the maximum may lie beyond it.
      edge = edge || (p[i] - unit[k] < lo[i] && lo[i] > lower[i]) ||
             (p[i] + unit[k] > hi[i] && hi[i] < upper[i]);
    }
    result.at_box_edge += edge;
    result.maxima.push_back(point);
  }

  const double tail = 0.5 * (1.0 - options.level);
  const double count = static_cast<double>(result.maxima.size());
  std::vector<double> means(dim, 0.0);
  for (size_t k = 0; k < dim; ++k) {
    std::vector<double> x;
    for (const auto& point : result.maxima) x.push_back(point[k]);
    std::sort(x.begin(), x.end());
    result.intervals.push_back({Percentile(x, tail), Percentile(x, 1.0 - tail)});
    for (double v : x) means[k] += v;
    means[k] /= count;
  }
  std::vector<std::vector<double>> cov(dim, std::vector<double>(dim, 0.0));
  for (const auto& point : result.maxima)
    for (size_t a = 0; a < dim; ++a)
      for (size_t b = 0; b < dim; ++b)
        cov[a][b] += (point[a] - means[a]) * (point[b] - means[b]) / (count - 1.0);
  result.correlation.assign(dim, std::vector<double>(dim, std::numeric_limits<double>::quiet_NaN()));
  for (size_t a = 0; a < dim; ++a) {
    result.standard_errors.push_back(std::sqrt(cov[a][a]));
    for (size_t b = 0; b < dim; ++b)
      if (cov[a][a] > 0.0 && cov[b][b] > 0.0)
        result.correlation[a][b] = cov[a][b] / std::sqrt(cov[a][a] * cov[b][b]);
  }
  result.engine_evaluations = cache.size();
  std::ostringstream method;
  method << "bootstrap over trajectories: " << options.replicates << " replicates, "
         << 100.0 * options.level << "% percentile intervals, pattern search from the "
         << "estimate on a lattice of " << options.refinements << " halvings";
  result.method = method.str();
  result.wall_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return result;
}

}  // namespace glimpse
