// Tests for inference/smoothed_likelihood.h: the exact gradient against central
// finite differences of the value, per-trajectory scores against the total, the
// limit as the temperature goes to 0, determinism, and the constructor's errors.
#include "inference/smoothed_likelihood.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "models/agent_model.h"
#include "test/inference/small_paper_dataset.h"

namespace glimpse {
namespace {

using ::testing::HasSubstr;

// Central-difference steps per parameter (r_obs, theta_obs, p_obs): far below the
// smoothing scales (100 t world units, t rad) of the temperatures tested.
const std::vector<double> kSteps = {1e-4, 1e-6, 1e-6};
// Gradient vs central differences: relative to max(|difference|, 1).
constexpr double kGradientRelativeTolerance = 1e-5;
// Per-trajectory scores vs the gradient: the same sums in the same order.
constexpr double kScoreRelativeTolerance = 1e-12;
// Over the temperatures below, the gap to the hard value shrinks at least this much.
constexpr double kRequiredShrink = 0.1;

const std::vector<double> kTruth = {40.0, 0.5, 0.7};
const std::vector<double> kLower = {20.0, 0.25, 0.3};
const std::vector<double> kUpper = {70.0, 1.0, 1.0};
// Points of the box at which the tests look, the truth among them.
const std::vector<std::vector<double>> kPoints = {kTruth, {45.0, 0.6, 0.5}, {50.0, 0.4, 0.6}};

std::shared_ptr<const Dataset> SmallData() {
  static const auto data = [] {
    return testing::SmallPaperDataset({.r_obs = 40.0, .theta_obs = 0.5, .p_obs = 0.7,
                                       .trajectories = 4, .max_steps = 500, .seed = 31});
  }();
  return data;
}

// One thread: the dataset is tiny, and a second thread only waits on a busy machine.
LikelihoodOptions Options(int threads = 1) {
  LikelihoodOptions options;
  options.threads = threads;
  return options;
}

TrajectoryLikelihood MakeEngine(const LikelihoodOptions& options = Options()) {
  return TrajectoryLikelihood(SmallData(), PaperAgentModel(), kLower, kUpper, options);
}

TEST(SmoothedLikelihoodTest, GradientMatchesCentralDifferences) {
  const auto engine = MakeEngine();
  const SmoothedLikelihood smooth(engine);
  for (double t : {0.01, 0.002}) {
    for (const auto& p : kPoints) {
      const SmoothedValue v = smooth.Evaluate(p, t);
      ASSERT_EQ(v.gradient.size(), 3u);
      ASSERT_TRUE(std::isfinite(v.value));
      EXPECT_TRUE(v.per_trajectory.empty());  // not asked for
      for (int k = 0; k < 3; ++k) {
        std::vector<double> plus = p, minus = p;
        plus[k] += kSteps[k];
        minus[k] -= kSteps[k];
        const double fd =
            (smooth.Evaluate(plus, t).value - smooth.Evaluate(minus, t).value) / (2.0 * kSteps[k]);
        EXPECT_NEAR(v.gradient[k], fd, kGradientRelativeTolerance * std::max(std::abs(fd), 1.0))
            << "parameter " << k << " at (" << p[0] << ", " << p[1] << ", " << p[2]
            << "), temperature " << t;
      }
    }
  }
}

TEST(SmoothedLikelihoodTest, PerTrajectoryScoresSumToTheGradient) {
  const auto engine = MakeEngine();
  const SmoothedLikelihood smooth(engine);
  for (const auto& p : kPoints) {
    const SmoothedValue total = smooth.Evaluate(p, 0.005);
    const SmoothedValue scores = smooth.Evaluate(p, 0.005, /*per_trajectory=*/true);
    // Asking for the scores changes nothing else.
    EXPECT_EQ(scores.value, total.value);
    EXPECT_EQ(scores.gradient, total.gradient);
    ASSERT_EQ(scores.per_trajectory.size(), SmallData()->trajectories.size());
    std::vector<double> sum(3, 0.0);
    for (const auto& g : scores.per_trajectory) {
      ASSERT_EQ(g.size(), 3u);
      for (int k = 0; k < 3; ++k) sum[k] += g[k];
    }
    for (int k = 0; k < 3; ++k)
      EXPECT_NEAR(sum[k], total.gradient[k], kScoreRelativeTolerance * std::abs(total.gradient[k]))
          << "parameter " << k;
  }
}

TEST(SmoothedLikelihoodTest, ApproachesTheHardLikelihoodAsTheTemperatureFalls) {
  const auto engine = MakeEngine();
  const SmoothedLikelihood smooth(engine);
  const std::vector<double> temperatures = {0.01, 0.003, 0.001, 3e-4, 1e-4};
  for (const auto& p : kPoints) {
    const double hard = engine.Evaluate(p).log_likelihood;
    double first_gap = 0.0, last_gap = std::numeric_limits<double>::infinity();
    for (double t : temperatures) {
      const double gap = std::abs(smooth.Evaluate(p, t).value - hard);
      EXPECT_LT(gap, last_gap) << "temperature " << t << " at (" << p[0] << ", " << p[1] << ", "
                               << p[2] << ")";
      if (t == temperatures.front()) first_gap = gap;
      last_gap = gap;
    }
    EXPECT_LT(last_gap, kRequiredShrink * first_gap)
        << "at (" << p[0] << ", " << p[1] << ", " << p[2] << ")";
  }
}

TEST(SmoothedLikelihoodTest, IsBitIdenticalOnOneAndTwoThreads) {
  const auto one = MakeEngine(Options(1)), two = MakeEngine(Options(2));
  const SmoothedLikelihood a(one), b(two);
  for (const auto& p : kPoints) {
    const SmoothedValue va = a.Evaluate(p, 0.003, true), vb = b.Evaluate(p, 0.003, true);
    EXPECT_EQ(va.value, vb.value);
    EXPECT_EQ(va.gradient, vb.gradient);
    EXPECT_EQ(va.per_trajectory, vb.per_trajectory);
  }
}

// The smoothed log-likelihood and its gradient by brute force: every subset of every
// step's candidates, its weight the plain product of q and 1 - q (candidates below
// kNegligibleWeight at q = 0, as the engine counts them), the terms summed in long
// double from their logs; subsets of zero weight are no terms. The gradient is the
// derivative of that sum, sum_s +-(w_s / factor_b) pi_s per candidate b, times dq_b.
SmoothedValue BruteForceSmoothed(const TrajectoryLikelihood& engine,
                                 const std::vector<double>& params, double temperature) {
  const auto& cache = engine.cache();
  const auto& observation = *engine.model().observation;
  const size_t n_par = params.size();
  long double total = 0.0L;
  std::vector<long double> gradient(n_par, 0.0L);
  for (size_t i = 0; i < cache.constant.size(); ++i) {
    total += cache.constant[i];
    size_t cand = cache.trajectory_candidates[i], table = cache.trajectory_tables[i];
    for (size_t k = cache.trajectory_begin[i]; k < cache.trajectory_begin[i + 1]; ++k) {
      const size_t nc = cache.steps[k].num_candidates;
      std::vector<long double> q(nc);
      std::vector<std::vector<double>> dq(nc, std::vector<double>(n_par, 0.0));
      for (size_t b = 0; b < nc; ++b) {
        double qb = 0.0;
        observation.SmoothProbability(cache.candidates[cand + b], params, temperature, &qb,
                                      dq[b]);
        q[b] = qb < SmoothedLikelihood::kNegligibleWeight ? 0.0L : std::min(qb, 1.0);
        if (q[b] == 0.0L) dq[b].assign(n_par, 0.0);
      }
      auto factor = [&](size_t s, size_t b) { return (s >> b) & 1u ? q[b] : 1.0L - q[b]; };
      std::vector<std::pair<size_t, long double>> terms;  // subset, log(w_s pi_s)
      for (size_t s = 0; s < (size_t{1} << nc); ++s) {
        long double a = cache.log_policy[table + s];
        bool zero = false;
        for (size_t b = 0; b < nc && !zero; ++b) {
          zero = factor(s, b) == 0.0L;
          if (!zero) a += std::log(factor(s, b));
        }
        if (!zero) terms.push_back({s, a});
      }
      long double best = -std::numeric_limits<long double>::infinity();
      for (const auto& [s, a] : terms) best = std::max(best, a);
      long double sum = 0.0L;
      std::vector<long double> dsum(nc, 0.0L);
      for (const auto& [s, a] : terms) {
        const long double e = std::exp(a - best);
        sum += e;
        for (size_t b = 0; b < nc; ++b)
          if (q[b] > 0.0L) dsum[b] += ((s >> b) & 1u ? e : -e) / factor(s, b);
      }
      total += best + std::log(sum);
      for (size_t b = 0; b < nc; ++b)
        for (size_t p = 0; p < n_par; ++p) gradient[p] += dsum[b] / sum * dq[b][p];
      cand += nc;
      table += size_t{1} << nc;
    }
  }
  SmoothedValue out;
  out.value = static_cast<double>(total);
  for (long double g : gradient) out.gradient.push_back(static_cast<double>(g));
  return out;
}

// Smoothed and brute-force sums: the same terms in another order and precision.
constexpr double kBruteForceRelativeTolerance = 1e-10;

// At p_obs = 1 a candidate well inside the smooth cone has q = 1: every subset leaving
// it out has weight 0, and the others must still be summed (in logs). Value and
// gradient match the brute force; at the truth, where no candidate sits at q within
// rounding of 1 while a better subset leaves it out, the gradient along r_obs and
// theta_obs (p_obs held at 1) also matches central differences.
TEST(SmoothedLikelihoodTest, IsExactAndFiniteAtPObsOne) {
  const auto data = testing::SmallPaperDataset(
      {.r_obs = 40.0, .theta_obs = 0.5, .p_obs = 1.0, .trajectories = 4, .max_steps = 500,
       .seed = 31});
  const TrajectoryLikelihood engine(data, PaperAgentModel(), kLower, kUpper, Options());
  ASSERT_EQ(engine.cache().live_steps, 0u);
  const SmoothedLikelihood smooth(engine);
  for (double t : {0.002, 0.0005}) {
    for (const std::vector<double>& p : {std::vector<double>{40.0, 0.5, 1.0}, {45.0, 0.6, 1.0},
                                         {50.0, 0.4, 1.0}}) {
      const std::string where = "at (" + std::to_string(p[0]) + ", " + std::to_string(p[1]) +
                                ", 1), temperature " + std::to_string(t);
      const SmoothedValue v = smooth.Evaluate(p, t);
      const SmoothedValue brute = BruteForceSmoothed(engine, p, t);
      EXPECT_NEAR(v.value, brute.value, kBruteForceRelativeTolerance * std::abs(brute.value))
          << where;
      for (int k = 0; k < 3; ++k) {
        EXPECT_TRUE(std::isfinite(v.gradient[k])) << k << " " << where;
        EXPECT_NEAR(v.gradient[k], brute.gradient[k],
                    kBruteForceRelativeTolerance * std::max(std::abs(brute.gradient[k]), 1.0))
            << "parameter " << k << " " << where;
      }
    }
  }
  const std::vector<double> truth = {40.0, 0.5, 1.0};
  const SmoothedValue v = smooth.Evaluate(truth, 0.002);
  for (int k = 0; k < 2; ++k) {
    std::vector<double> plus = truth, minus = truth;
    plus[k] += kSteps[k];
    minus[k] -= kSteps[k];
    const double fd = (smooth.Evaluate(plus, 0.002).value - smooth.Evaluate(minus, 0.002).value) /
                      (2.0 * kSteps[k]);
    EXPECT_NEAR(v.gradient[k], fd, kGradientRelativeTolerance * std::max(std::abs(fd), 1.0))
        << "parameter " << k;
  }
}

// Away from p_obs = 1 too: value and gradient (p_obs's among them) against the brute
// force over every subset, where the other tests check only limits and differences.
TEST(SmoothedLikelihoodTest, MatchesTheBruteForceBelowPObsOne) {
  const auto engine = MakeEngine();
  ASSERT_EQ(engine.cache().live_steps, 0u);
  const SmoothedLikelihood smooth(engine);
  for (double t : {0.01, 0.001}) {
    for (const std::vector<double>& p : kPoints) {
      const SmoothedValue v = smooth.Evaluate(p, t);
      const SmoothedValue brute = BruteForceSmoothed(engine, p, t);
      EXPECT_NEAR(v.value, brute.value, kBruteForceRelativeTolerance * std::abs(brute.value))
          << p[0] << " " << p[1] << " " << p[2] << " at " << t;
      for (int k = 0; k < 3; ++k)
        EXPECT_NEAR(v.gradient[k], brute.gradient[k],
                    kBruteForceRelativeTolerance * std::max(std::abs(brute.gradient[k]), 1.0))
            << "parameter " << k << " at " << p[0] << " " << p[1] << " " << p[2];
    }
  }
}

TEST(SmoothedLikelihoodTest, RefusesWhatTheEngineRefuses) {
  const auto engine = MakeEngine();
  const SmoothedLikelihood smooth(engine);
  auto error = [&](std::vector<double> params, double temperature) -> std::string {
    try {
      smooth.Evaluate(params, temperature);
    } catch (const std::invalid_argument& e) {
      return e.what();
    }
    return "(no error)";
  };
  // Two values for three parameters once read and wrote past the vectors' ends.
  EXPECT_THAT(error({40.0, 0.5}, 0.01), HasSubstr("expected 3 parameters, got 2"));
  EXPECT_THAT(error({80.0, 0.5, 0.7}, 0.01), HasSubstr("r_obs = 80"));
  EXPECT_THAT(error(kTruth, 0.0), HasSubstr("temperature"));
  EXPECT_THAT(error(kTruth, std::nan("")), HasSubstr("temperature"));
  EXPECT_EQ(error(kTruth, 0.01), "(no error)");
}

TEST(SmoothedLikelihoodTest, RefusesLiveSteps) {
  LikelihoodOptions options = Options();
  options.max_exact_candidates = 2;
  const auto engine = MakeEngine(options);
  ASSERT_GT(engine.cache().live_steps, 0u);
  try {
    const SmoothedLikelihood smooth(engine);
    FAIL() << "an engine with live steps was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_THAT(std::string(e.what()), HasSubstr("max_exact_candidates"));
  }
}

}  // namespace
}  // namespace glimpse
