// Tests for estimators/bootstrap.h: the weighted objective against the engine by hand,
// the multinomial weights, bit-identical results on 1 and 2 threads, intervals that
// contain the estimate and agree in width with the profile intervals, and misuse
// messages that name the field.
#include "estimators/bootstrap.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <iterator>
#include <limits>
#include <memory>
#include <numeric>
#include <stdexcept>
#include <string>
#include <vector>

#include "estimators/observation_fit.h"
#include "models/agent_model.h"
#include "test/inference/small_paper_dataset.h"

namespace glimpse {
namespace {

using ::testing::HasSubstr;

const std::vector<double> kTruth = {45.0, 0.45, 0.7};
const std::vector<double> kLower = {20.0, 0.25, 0.3}, kUpper = {70.0, 1.0, 1.0};
// The bootstrap and profile widths are two estimates of one spread: within this factor.
constexpr double kWidthFactor = 3.0;
// Few replicates keep the tests to seconds; the statistics need no more here.
constexpr int kReplicates = 40;

std::shared_ptr<const Dataset> Data() {
  static const auto data = [] {
    return testing::SmallPaperDataset({.r_obs = kTruth[0], .theta_obs = kTruth[1],
                                       .p_obs = kTruth[2], .trajectories = 40,
                                       .max_steps = 600, .seed = 3});
  }();
  return data;
}

LikelihoodOptions Threads(int threads) {
  LikelihoodOptions options;
  options.threads = threads;
  return options;
}

TEST(BootstrapTest, UnitWeightsGiveThePlainLogLikelihood) {
  const TrajectoryLikelihood engine(Data(), PaperAgentModel(), kLower, kUpper,
                                    Threads(1));
  const LikelihoodResult r = engine.Evaluate(std::vector<double>{46.0, 0.47, 0.65});
  const std::vector<int> ones(r.per_trajectory.size(), 1);
  // Same terms, same order: the same bits.
  EXPECT_EQ(WeightedLogLikelihood(r.per_trajectory, ones), r.log_likelihood);
  // By hand: trajectory 0 twice, 1 left out, 2 once.
  std::vector<int> w(r.per_trajectory.size(), 0);
  w[0] = 2, w[2] = 1;
  EXPECT_EQ(WeightedLogLikelihood(r.per_trajectory, w),
            2.0 * r.per_trajectory[0] + r.per_trajectory[2]);
  // A -inf term counts only where its trajectory is drawn.
  std::vector<double> terms = {-1.0, -std::numeric_limits<double>::infinity(), -2.0};
  EXPECT_EQ(WeightedLogLikelihood(terms, std::vector<int>{1, 0, 3}), -7.0);
  EXPECT_EQ(WeightedLogLikelihood(terms, std::vector<int>{1, 1, 1}),
            -std::numeric_limits<double>::infinity());
}

TEST(BootstrapTest, WeightsAreAMultinomialDrawAddressedBySeedAndReplicate) {
  const size_t n = 40;
  const std::vector<int> w = BootstrapWeights(7, 3, n);
  ASSERT_EQ(w.size(), n);
  EXPECT_EQ(std::accumulate(w.begin(), w.end(), 0), static_cast<int>(n));
  for (int v : w) EXPECT_GE(v, 0);
  EXPECT_EQ(BootstrapWeights(7, 3, n), w);  // a pure function of its address
  EXPECT_NE(BootstrapWeights(7, 4, n), w);
  EXPECT_NE(BootstrapWeights(8, 3, n), w);
  // About a third of the trajectories are left out of a replicate ((1 - 1/n)^n).
  const auto zeros = std::count(w.begin(), w.end(), 0);
  EXPECT_GT(zeros, 4);
  EXPECT_LT(zeros, 25);
}

BootstrapResult RunBootstrap(int threads, uint64_t seed) {
  const TrajectoryLikelihood engine(Data(), PaperAgentModel(), kLower, kUpper,
                                    Threads(threads));
  BootstrapOptions options;
  options.replicates = 12;
  options.seed = seed;
  return BootstrapIntervals(engine, {kTruth[0], kTruth[1], 0.68}, {0, 2}, kLower, kUpper,
                            {0.5, 0.03}, options);
}

TEST(BootstrapTest, SameSeedSameResultOnOneAndTwoThreads) {
  const BootstrapResult one = RunBootstrap(1, 5), two = RunBootstrap(2, 5);
  EXPECT_EQ(one.maxima, two.maxima);
  EXPECT_EQ(one.intervals, two.intervals);
  EXPECT_EQ(one.standard_errors, two.standard_errors);
  EXPECT_EQ(one.engine_evaluations, two.engine_evaluations);
  EXPECT_EQ(one.seed, 5u);
  // Started at the truth, not at the data's maximum: the full-data search climbs.
  EXPECT_GT(one.full_data_gain, 0.0);
  EXPECT_EQ(one.full_data_gain, two.full_data_gain);
  EXPECT_NE(RunBootstrap(1, 6).maxima, one.maxima);
}

FitOptions BootstrapFit(const std::vector<std::string>& parameters) {
  FitOptions options;
  options.estimator = "profile";
  options.parameters = parameters;
  options.bounds = {{"r_obs", {kLower[0], kUpper[0]}},
                    {"theta_obs", {kLower[1], kUpper[1]}},
                    {"p_obs", {kLower[2], kUpper[2]}}};
  options.start = {{"r_obs", 46.0}, {"theta_obs", 0.46}, {"p_obs", 0.6}};
  for (auto it = options.start.begin(); it != options.start.end();)
    it = std::count(parameters.begin(), parameters.end(), it->first)
             ? std::next(it)
             : options.start.erase(it);
  for (auto it = options.bounds.begin(); it != options.bounds.end();)
    it = std::count(parameters.begin(), parameters.end(), it->first)
             ? std::next(it)
             : options.bounds.erase(it);
  options.likelihood.threads = 1;
  options.bootstrap = true;
  options.bootstrap_options.replicates = kReplicates;
  return options;
}

void ExpectAgreesWithProfile(const FitResult& fit) {
  const BootstrapResult& b = fit.bootstrap;
  ASSERT_EQ(b.intervals.size(), fit.estimated.size()) << b.BriefReport();
  ASSERT_EQ(b.standard_errors.size(), fit.estimated.size());
  ASSERT_EQ(b.maxima.size(), static_cast<size_t>(kReplicates));
  for (size_t k = 0; k < fit.estimated.size(); ++k) {
    const std::string& name = fit.estimated[k];
    const int i = static_cast<int>(std::find(fit.names.begin(), fit.names.end(), name) -
                                   fit.names.begin());
    const auto [lo, hi] = b.intervals[k];
    const double estimate = fit.estimate.params[i];
    EXPECT_LE(lo, estimate) << name << "; " << b.BriefReport();
    EXPECT_GE(hi, estimate) << name;
    EXPECT_GT(hi - lo, 0.0) << name;
    EXPECT_GT(b.standard_errors[k], 0.0) << name;
    const double profile =
        fit.estimate.intervals[k].second - fit.estimate.intervals[k].first;
    EXPECT_LT(hi - lo, kWidthFactor * profile) << name << ": profile " << profile;
    EXPECT_GT(hi - lo, profile / kWidthFactor) << name << ": profile " << profile;
  }
  // The correlation is that of the replicates' maxima, computed here in two passes.
  const size_t dim = fit.estimated.size();
  ASSERT_EQ(b.correlation.size(), dim);
  for (size_t a = 0; a < dim; ++a)
    for (size_t c = 0; c < dim; ++c) {
      double ma = 0.0, mc = 0.0;
      for (const auto& m : b.maxima) ma += m[a] / kReplicates, mc += m[c] / kReplicates;
      double sac = 0.0, saa = 0.0, scc = 0.0;
      for (const auto& m : b.maxima) {
        sac += (m[a] - ma) * (m[c] - mc);
        saa += (m[a] - ma) * (m[a] - ma);
        scc += (m[c] - mc) * (m[c] - mc);
      }
      EXPECT_NEAR(b.correlation[a][c], sac / std::sqrt(saa * scc), 1e-9) << a << ", " << c;
    }
  // Intervals and standard errors from the maxima, recomputed: R's type-7 percentiles
  // at 2.5% and 97.5% (h = (N - 1) p, interpolated between order statistics) and the
  // sample standard deviation.
  for (size_t k = 0; k < dim; ++k) {
    std::vector<double> x;
    for (const auto& m : b.maxima) x.push_back(m[k]);
    std::sort(x.begin(), x.end());
    auto type7 = [&](double p) {
      const double h = (x.size() - 1) * p;
      const size_t j = static_cast<size_t>(std::floor(h));
      return j + 1 < x.size() ? x[j] + (h - j) * (x[j + 1] - x[j]) : x[j];
    };
    EXPECT_NEAR(b.intervals[k].first, type7(0.025), 1e-12) << k;
    EXPECT_NEAR(b.intervals[k].second, type7(0.975), 1e-12) << k;
    double mean = 0.0, ss = 0.0;
    for (double v : x) mean += v / x.size();
    for (double v : x) ss += (v - mean) * (v - mean);
    EXPECT_NEAR(b.standard_errors[k], std::sqrt(ss / (x.size() - 1)), 1e-12) << k;
  }
  // The fit's estimate is the exact maximum: the full-data search stays there.
  EXPECT_EQ(b.full_data_gain, 0.0) << b.BriefReport();
  EXPECT_EQ(b.at_box_edge, 0) << b.BriefReport();
  EXPECT_EQ(b.budget_exhausted, 0) << b.BriefReport();
  EXPECT_THAT(b.method, HasSubstr("bootstrap"));
}

TEST(BootstrapTest, SmoothParameterIntervalContainsTheEstimateAndMatchesTheProfile) {
  ExpectAgreesWithProfile(
      FitObservationModel(Data(), PaperAgentModel(), BootstrapFit({"p_obs"})));
}

TEST(BootstrapTest, ConeIntervalsContainTheEstimateAndMatchTheProfile) {
  ExpectAgreesWithProfile(FitObservationModel(Data(), PaperAgentModel(),
                                              BootstrapFit({"r_obs", "theta_obs"})));
}

TEST(BootstrapTest, OffByDefault) {
  FitOptions options = BootstrapFit({"p_obs"});
  options.bootstrap = false;
  const FitResult fit = FitObservationModel(Data(), PaperAgentModel(), options);
  EXPECT_TRUE(fit.bootstrap.intervals.empty());
  EXPECT_FALSE(FitOptions{}.bootstrap);
}

std::string BootstrapError(const BootstrapOptions& options,
                           std::vector<double> steps = {0.01}) {
  const TrajectoryLikelihood engine(Data(), PaperAgentModel(), kLower, kUpper,
                                    Threads(1));
  try {
    BootstrapIntervals(engine, kTruth, {2}, kLower, kUpper, steps, options);
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(BootstrapTest, BadOptionsNameTheField) {
  BootstrapOptions o;
  o.replicates = 1;
  EXPECT_THAT(BootstrapError(o), HasSubstr("replicates = 1; must be >= 2"));
  o = {};
  o.max_evaluations = 0;
  EXPECT_THAT(BootstrapError(o), HasSubstr("max_evaluations = 0"));
  o = {};
  o.refinements = -1;
  EXPECT_THAT(BootstrapError(o), HasSubstr("refinements = -1"));
  o = {};
  o.box_steps = 0.5;
  EXPECT_THAT(BootstrapError(o), HasSubstr("box_steps"));
  o = {};
  o.level = 1.5;
  EXPECT_THAT(BootstrapError(o), HasSubstr("level"));
  EXPECT_THAT(BootstrapError({}, {0.0}), HasSubstr("initial_steps[0] = 0"));
  EXPECT_THAT(BootstrapError({}, {0.01, 0.01}), HasSubstr("initial_steps"));
  // Through the fit, before any work.
  FitOptions fit = BootstrapFit({"p_obs"});
  fit.bootstrap_options.replicates = 0;
  try {
    FitObservationModel(Data(), PaperAgentModel(), fit);
    ADD_FAILURE() << "no error";
  } catch (const std::invalid_argument& e) {
    EXPECT_THAT(std::string(e.what()), HasSubstr("bootstrap: replicates = 0"));
  }
}

}  // namespace
}  // namespace glimpse
