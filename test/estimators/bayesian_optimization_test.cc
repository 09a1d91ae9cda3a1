// Tests for estimators/bayesian_optimization.h: BO finds the maxima of 1-D and 2-D
// test functions within a small budget, the corner of a sharp asymmetric step
// objective recovered to a stated tolerance, the same seed gives the same run, the
// options name their faults, the paper preset, the budget and the stopping reasons.
#include "estimators/bayesian_optimization.h"
#include "estimators/bayesian_optimization_proposal.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace glimpse {
namespace {

using ::testing::HasSubstr;

constexpr double kPi = 3.14159265358979323846;
// Optimisation tolerances, as fractions of the box width and in objective units. Over
// seeds 1-20 the worst errors seen were 1.2e-7 (1-D value, <= 29 evaluations) and
// 7e-5 (Branin value, <= 40 evaluations).
constexpr double kLocationTolerance1d = 1e-2;
constexpr double kValueTolerance1d = 1e-4;
constexpr double kBraninValueTolerance = 1e-3;
constexpr double kBraninLocationTolerance = 0.01;  // of the box width
constexpr int kSmallBudget = 40;

TEST(LatinHypercubeTest, OnePointPerStratumInEveryDimension) {
  const RandomStream rng(5, RandomStream::Purpose::kEstimator);
  const int m = 50, d = 3;
  const Eigen::MatrixXd u = internal::LatinHypercube(rng, 1, 0, m, d);
  for (int k = 0; k < d; ++k) {
    std::vector<int> count(m, 0);
    for (int i = 0; i < m; ++i) {
      ASSERT_GT(u(i, k), 0.0);
      ASSERT_LT(u(i, k), 1.0);
      ++count[static_cast<int>(u(i, k) * m)];
    }
    for (int c : count) EXPECT_EQ(c, 1);
  }
}

// A problem over a function of the estimated parameters; counts the calls.
struct CountedProblem {
  EstimationProblem problem;
  std::shared_ptr<int> calls = std::make_shared<int>(0);
};

CountedProblem MakeProblem(std::function<double(const std::vector<double>&)> f,
                           std::vector<double> lower, std::vector<double> upper,
                           std::vector<double> start, std::vector<int> estimated,
                           double standard_error = 0.0) {
  CountedProblem c;
  auto calls = c.calls;
  c.problem.objective = [f, calls, standard_error](const std::vector<double>& p) {
    ++*calls;
    return ObjectiveValue{f(p), standard_error};
  };
  for (size_t i = 0; i < lower.size(); ++i)
    c.problem.names.push_back(std::string("p").append(std::to_string(i)));
  c.problem.estimated = std::move(estimated);
  c.problem.lower = std::move(lower);
  c.problem.upper = std::move(upper);
  c.problem.start = std::move(start);
  return c;
}

// A 1-D function with two local maxima on [0, 3]; the global one found on a fine grid.
double TwoPeaks(double x) {
  return std::sin(3.0 * x) + 0.5 * std::cos(7.0 * x) - 0.1 * x;
}

TEST(BayesianOptimizationTest, FindsTheMaximumOfA1dFunction) {
  double best_x = 0.0, best = -1e300;
  for (int i = 0; i <= 300000; ++i) {
    const double x = 3.0 * i / 300000.0;
    if (TwoPeaks(x) > best) best = TwoPeaks(x), best_x = x;
  }
  CountedProblem c =
      MakeProblem([](const std::vector<double>& p) { return TwoPeaks(p[0]); }, {0.0},
                  {3.0}, {2.0}, {0});
  EstimatorOptions options;
  options.seed = 3;
  options.max_evaluations = kSmallBudget;
  const EstimateResult r = BayesianOptimization().Estimate(c.problem, options);
  EXPECT_NEAR(r.params[0], best_x, kLocationTolerance1d * 3.0) << r.summary.FullReport();
  EXPECT_NEAR(r.log_likelihood, best, kValueTolerance1d) << r.summary.FullReport();
  EXPECT_EQ(r.log_likelihood, TwoPeaks(r.params[0]));  // evaluated at the recommendation
  EXPECT_EQ(r.summary.final_value, r.log_likelihood);
  EXPECT_LE(r.summary.evaluations, kSmallBudget);
  EXPECT_EQ(r.summary.evaluations, *c.calls);
  EXPECT_EQ(r.summary.estimator, "bo");
}

// Branin (Dixon and Szego 1978), negated: maximum -0.397887 at (-pi, 12.275),
// (pi, 2.275) and (9.42478, 2.475) on [-5, 10] x [0, 15].
double NegativeBranin(double x1, double x2) {
  const double b = 5.1 / (4.0 * kPi * kPi), c = 5.0 / kPi, t = 1.0 / (8.0 * kPi);
  const double q = x2 - b * x1 * x1 + c * x1 - 6.0;
  return -(q * q + 10.0 * (1.0 - t) * std::cos(x1) + 10.0);
}

TEST(BayesianOptimizationTest, FindsTheMaximumOfNegativeBranin) {
  // A third parameter held fixed checks the mapping of `estimated`.
  CountedProblem c =
      MakeProblem([](const std::vector<double>& p) { return NegativeBranin(p[0], p[2]); },
                  {-5.0, 0.0, 0.0}, {10.0, 1.0, 15.0}, {2.5, 0.25, 7.5}, {0, 2});
  EstimatorOptions options;
  options.seed = 1;
  options.max_evaluations = kSmallBudget;
  // Branin is smooth and of modest range: model it unwarped (the default warp is for
  // log-likelihoods spanning orders of magnitude).
  BayesianOptimization::Options o;
  o.warp_outputs = false;
  const EstimateResult r = BayesianOptimization(o).Estimate(c.problem, options);
  EXPECT_NEAR(r.log_likelihood, -0.397887, kBraninValueTolerance)
      << r.summary.FullReport();
  const double optima[3][2] = {{-kPi, 12.275}, {kPi, 2.275}, {9.42478, 2.475}};
  double nearest = 1e300;
  for (const auto& o : optima)
    nearest = std::min(
        nearest,
        std::max(std::abs(r.params[0] - o[0]), std::abs(r.params[2] - o[1])) / 15.0);
  EXPECT_LT(nearest, kBraninLocationTolerance) << r.summary.FullReport();
  EXPECT_EQ(r.params[1], 0.25);
  EXPECT_LE(r.summary.evaluations, kSmallBudget);
  EXPECT_EQ(r.summary.evaluations, *c.calls);
}

TEST(BayesianOptimizationTest, ConvergesOnAQuadraticAndSaysWhy) {
  auto quadratic = [](const std::vector<double>& p) {
    return -4.0 * (p[0] - 0.3) * (p[0] - 0.3) - (p[1] + 0.5) * (p[1] + 0.5);
  };
  EstimatorOptions options;
  options.max_evaluations = 200;
  {  // The default: the trust region collapses around the maximiser.
    CountedProblem c = MakeProblem(quadratic, {-1.0, -1.0}, {1.0, 1.0}, {0.9, 0.9}, {0, 1});
    const EstimateResult r = BayesianOptimization().Estimate(c.problem, options);
    EXPECT_NEAR(r.params[0], 0.3, 1e-4);
    EXPECT_NEAR(r.params[1], -0.5, 1e-4);
    EXPECT_EQ(r.summary.termination, TerminationType::kConverged) << r.summary.FullReport();
    EXPECT_THAT(r.summary.message, HasSubstr("trust region collapsed"));
    EXPECT_LT(r.summary.evaluations, 200);
  }
  {  // Without one: the EI or stall stops.
    CountedProblem c = MakeProblem(quadratic, {-1.0, -1.0}, {1.0, 1.0}, {0.9, 0.9}, {0, 1});
    BayesianOptimization::Options o;
    o.trust_region = false;
    const EstimateResult r = BayesianOptimization(o).Estimate(c.problem, options);
    EXPECT_NEAR(r.params[0], 0.3, 1e-2);
    EXPECT_NEAR(r.params[1], -0.5, 1e-2);
    EXPECT_TRUE(r.summary.termination == TerminationType::kConverged ||
                r.summary.termination == TerminationType::kNoImprovement)
        << r.summary.FullReport();
    if (r.summary.termination == TerminationType::kConverged)
      EXPECT_THAT(r.summary.message, HasSubstr("expected improvement"));
    else
      EXPECT_THAT(r.summary.message, HasSubstr("recommendation moved less than"));
    EXPECT_LT(r.summary.evaluations, 200);
  }
}

// A step objective shaped like the cone likelihood (inference/): a cliff on the
// small-cone side, a gentle staircase on the other. Steps of kStep (relative) in each
// of r and theta; each step into the cliff costs kCliffStep, each step away kSlopeStep,
// so the maximisers (value 0) are [r*, r* (1 + kStep)) x [theta*, theta* (1 + kStep)).
constexpr double kCornerR = 55.0, kCornerTheta = 0.392;
constexpr double kStep = 1e-5;
constexpr double kCliffStep = 1e4, kSlopeStep = 1.0;
// The corner is recovered to this relative error (the paper-obs target: 0.1%) within
// kCornerBudget evaluations. Over seeds 1-20 the worst error seen was 2.0e-5 (<= 201
// evaluations); without the trust region 5% to 53%. With a smooth third parameter
// (kSmoothCurvature, like p_obs) seeds 1-10 gave at worst 4.3e-4 on the corner and
// 3e-4 on it (<= 288 evaluations); a cube-shaped box left it up to 0.7 off.
constexpr double kCornerTolerance = 1e-3;
constexpr int kCornerBudget = 400;
constexpr double kSmoothCurvature = 2000.0, kSmoothMaximiser = 0.7;
constexpr double kSmoothTolerance = 0.01;  // absolute, as for p_obs
constexpr int kJointBudget = 600;

double SharpCorner(double r, double theta) {
  auto side = [](double x, double corner) {
    const double steps = std::floor((x / corner - 1.0) / kStep);
    return steps < 0.0 ? kCliffStep * steps : -kSlopeStep * steps;
  };
  return side(r, kCornerR) + side(theta, kCornerTheta);
}

TEST(BayesianOptimizationTest, RecoversTheCornerOfASharpAsymmetricStep) {
  // The paper's bounds and start (mid-box).
  CountedProblem c = MakeProblem(
      [](const std::vector<double>& p) { return SharpCorner(p[0], p[1]); },
      {10.0, 0.1}, {125.0, 1.25}, {67.5, 0.675}, {0, 1});
  EstimatorOptions options;
  options.seed = 1;
  options.max_evaluations = kCornerBudget;
  const EstimateResult r = BayesianOptimization().Estimate(c.problem, options);
  EXPECT_NEAR(r.params[0] / kCornerR, 1.0, kCornerTolerance) << r.summary.FullReport();
  EXPECT_NEAR(r.params[1] / kCornerTheta, 1.0, kCornerTolerance) << r.summary.FullReport();
  EXPECT_EQ(r.summary.termination, TerminationType::kConverged) << r.summary.FullReport();
  EXPECT_THAT(r.summary.message, HasSubstr("trust region collapsed"));
  // The result is the best observation, as observed.
  EXPECT_EQ(r.log_likelihood, SharpCorner(r.params[0], r.params[1]));
  EXPECT_EQ(r.summary.evaluations, *c.calls);
}

TEST(BayesianOptimizationTest, RecoversASmoothParameterBesideTheCorner) {
  // The joint fit's shape: the box must stay long in the smooth coordinate while it
  // closes on the corner in the other two.
  CountedProblem c = MakeProblem(
      [](const std::vector<double>& p) {
        return SharpCorner(p[0], p[1]) -
               kSmoothCurvature * (p[2] - kSmoothMaximiser) * (p[2] - kSmoothMaximiser);
      },
      {10.0, 0.1, 0.0}, {125.0, 1.25, 1.0}, {67.5, 0.675, 0.5}, {0, 1, 2});
  EstimatorOptions options;
  options.seed = 1;
  options.max_evaluations = kJointBudget;
  const EstimateResult r = BayesianOptimization().Estimate(c.problem, options);
  EXPECT_NEAR(r.params[0] / kCornerR, 1.0, kCornerTolerance) << r.summary.FullReport();
  EXPECT_NEAR(r.params[1] / kCornerTheta, 1.0, kCornerTolerance) << r.summary.FullReport();
  EXPECT_NEAR(r.params[2], kSmoothMaximiser, kSmoothTolerance) << r.summary.FullReport();
  EXPECT_EQ(r.summary.termination, TerminationType::kConverged) << r.summary.FullReport();
}

TEST(BayesianOptimizationTest, SameSeedGivesTheSameRun) {
  auto run = [](uint64_t seed) {
    CountedProblem c = MakeProblem(
        [](const std::vector<double>& p) { return NegativeBranin(p[0], p[1]); },
        {-5.0, 0.0}, {10.0, 15.0}, {0.0, 0.0}, {0, 1});
    EstimatorOptions options;
    options.seed = seed;
    options.max_evaluations = 20;
    return BayesianOptimization().Estimate(c.problem, options);
  };
  const EstimateResult a = run(9), b = run(9), other = run(10);
  EXPECT_EQ(a.params, b.params);
  EXPECT_EQ(a.log_likelihood, b.log_likelihood);
  EXPECT_EQ(a.summary.evaluations, b.summary.evaluations);
  ASSERT_EQ(a.summary.trace.size(), b.summary.trace.size());
  for (size_t i = 0; i < a.summary.trace.size(); ++i) {
    EXPECT_EQ(a.summary.trace[i].best_point, b.summary.trace[i].best_point);
    EXPECT_EQ(a.summary.trace[i].best_value, b.summary.trace[i].best_value);
  }
  EXPECT_EQ(a.summary.seed, 9u);
  EXPECT_NE(a.params, other.params);
}

TEST(BayesianOptimizationTest, RespectsTheBudget) {
  for (int budget : {1, 2, 5, 7, 12}) {
    CountedProblem c =
        MakeProblem([](const std::vector<double>& p) { return -p[0] * p[0]; }, {-1.0},
                    {1.0}, {0.5}, {0});
    EstimatorOptions options;
    options.max_evaluations = budget;
    const EstimateResult r = BayesianOptimization().Estimate(c.problem, options);
    EXPECT_LE(r.summary.evaluations, budget);
    EXPECT_EQ(r.summary.evaluations, *c.calls);
    EXPECT_EQ(r.summary.termination, TerminationType::kMaxEvaluations)
        << "budget " << budget;
    EXPECT_THAT(r.summary.message, HasSubstr("max_evaluations"));
    EXPECT_TRUE(std::isfinite(r.log_likelihood));
  }
}

TEST(BayesianOptimizationTest, FillsTheTraceAndCallsProgress) {
  CountedProblem c =
      MakeProblem([](const std::vector<double>& p) { return TwoPeaks(p[0]); }, {0.0},
                  {3.0}, {1.0}, {0});
  BayesianOptimization::Options o;
  o.max_iterations = 6;
  o.ei_tolerance = 0.0;
  o.stall_iterations = 0;
  int calls = 0, last_evaluations = 0;
  EstimatorOptions options;
  options.progress = [&](int, int evaluations, double) {
    ++calls;
    EXPECT_GE(evaluations, last_evaluations);
    last_evaluations = evaluations;
  };
  const EstimateResult r = BayesianOptimization(o).Estimate(c.problem, options);
  EXPECT_EQ(r.summary.termination, TerminationType::kMaxIterations);
  EXPECT_EQ(r.summary.iterations, 6);
  // The start and 3 design points (2 dim + 2 = 4), 6 iterations; with the trust region
  // and an exact objective the result is the best observation, not evaluated again.
  EXPECT_EQ(r.summary.evaluations, 4 + 6);
  ASSERT_EQ(r.summary.trace.size(), 7u);  // after the design and after each iteration
  EXPECT_EQ(calls, 7);
  EXPECT_EQ(r.summary.trace.front().evaluations, 4);
  EXPECT_EQ(r.summary.trace.back().evaluations, 10);
  for (const TracePoint& t : r.summary.trace) {
    ASSERT_EQ(t.best_point.size(), 1u);
    EXPECT_GE(t.best_point[0], 0.0);
    EXPECT_LE(t.best_point[0], 3.0);
  }
  EXPECT_EQ(r.summary.trace.back().best_point[0], r.params[0]);
}

TEST(BayesianOptimizationTest, NoisyObjectiveUsesTheStandardError) {
  // Deterministic pseudo-noise of standard deviation ~0.05 around a smooth peak at 0.6.
  auto noisy = [](const std::vector<double>& p) {
    const double x = p[0];
    const double wiggle = std::sin(1e4 * x) * 0.05 * std::sqrt(2.0);
    return -(x - 0.6) * (x - 0.6) * 4.0 + wiggle;
  };
  CountedProblem c = MakeProblem(noisy, {0.0}, {1.0}, {0.1}, {0}, 0.05);
  EstimatorOptions options;
  options.max_evaluations = 40;
  const EstimateResult r = BayesianOptimization().Estimate(c.problem, options);
  EXPECT_NEAR(r.params[0], 0.6, 0.08) << r.summary.FullReport();
}

TEST(BayesianOptimizationTest, CountsAndReplacesNonFiniteValues) {
  // -inf beyond x = 0.8 (a likelihood cliff), maximum at 0.7 just before it.
  auto cliff = [](const std::vector<double>& p) {
    return p[0] > 0.8 ? -std::numeric_limits<double>::infinity()
                      : -(p[0] - 0.7) * (p[0] - 0.7);
  };
  int non_finite = 0;
  CountedProblem c = MakeProblem(
      [&](const std::vector<double>& p) {
        const double v = cliff(p);
        if (!std::isfinite(v)) ++non_finite;
        return v;
      },
      {0.0}, {1.0}, {0.2}, {0});
  EstimatorOptions options;
  options.max_evaluations = 40;
  const EstimateResult r = BayesianOptimization().Estimate(c.problem, options);
  EXPECT_GT(non_finite, 0);
  EXPECT_EQ(r.summary.non_finite_evaluations, non_finite);
  EXPECT_NEAR(r.params[0], 0.7, 0.03) << r.summary.FullReport();
  EXPECT_TRUE(std::isfinite(r.log_likelihood));
}

TEST(BayesianOptimizationTest, NonFiniteRecommendationFallsBackInTheFittedUnits) {
  // A noisy objective (declared standard error, values noise-free) whose last call,
  // the recommendation's, is NaN. The GP of the trust region is fitted in its box's
  // units; asked in the unit box's, it ranks the points by the mean at other places.
  // The truth: on a smooth peak with tiny noise the point of best posterior mean is
  // (within a few standard errors) the best observation, near the peak.
  constexpr double kSe = 1e-4;
  constexpr double kPeak = 0.63;
  constexpr int kBudget = 30;
  auto f = [](double x) { return -4.0 * (x - kPeak) * (x - kPeak); };
  int calls = 0;
  double best_observed = -std::numeric_limits<double>::infinity();
  CountedProblem c = MakeProblem(
      [&](const std::vector<double>& p) {
        if (++calls == kBudget) return std::numeric_limits<double>::quiet_NaN();
        best_observed = std::max(best_observed, f(p[0]));
        return f(p[0]);
      },
      {0.0}, {1.0}, {0.1}, {0}, kSe);
  BayesianOptimization::Options o;
  o.trust_region_initial_length = 0.2;  // a box smaller than the bounds from the start
  EstimatorOptions options;
  options.max_evaluations = kBudget;
  const EstimateResult r = BayesianOptimization(o).Estimate(c.problem, options);
  ASSERT_EQ(calls, kBudget) << r.summary.FullReport();
  EXPECT_THAT(r.summary.message, HasSubstr("best posterior mean"));
  EXPECT_EQ(r.log_likelihood, f(r.params[0]));  // an evaluated point, as evaluated
  EXPECT_GE(r.log_likelihood, best_observed - 3.0 * kSe) << r.summary.FullReport();
  EXPECT_NEAR(r.params[0], kPeak, 0.02);
}

TEST(BayesianOptimizationTest, EveryEvaluationNonFiniteIsAFailure) {
  CountedProblem c = MakeProblem(
      [](const std::vector<double>&) { return std::numeric_limits<double>::quiet_NaN(); },
      {0.0, 0.0}, {1.0, 1.0}, {0.5, 0.5}, {0, 1});
  EstimatorOptions options;
  options.max_evaluations = 15;
  const EstimateResult r = BayesianOptimization().Estimate(c.problem, options);
  EXPECT_EQ(r.summary.termination, TerminationType::kFailure);
  EXPECT_THAT(r.summary.message, HasSubstr("non-finite"));
  EXPECT_EQ(r.summary.non_finite_evaluations, r.summary.evaluations);
  EXPECT_LE(r.summary.evaluations, 15);
  EXPECT_EQ(r.params, c.problem.start);
}

TEST(BayesianOptimizationTest, OptionsNameTheViolatedField) {
  struct Case {
    std::function<void(BayesianOptimization::Options*)> spoil;
    std::string field;
  };
  const std::vector<Case> cases = {
      {[](auto* o) { o->initial_points = -1; }, "initial_points = -1"},
      {[](auto* o) { o->max_iterations = -2; }, "max_iterations = -2"},
      {[](auto* o) { o->kappa = -1.0; }, "kappa = -1"},
      {[](auto* o) { o->candidates = 0; }, "candidates = 0"},
      {[](auto* o) { o->refine_candidates = -1; }, "refine_candidates"},
      {[](auto* o) { o->refine_evaluations = -1; }, "refine_evaluations"},
      {[](auto* o) { o->ei_tolerance = -1e-3; }, "ei_tolerance"},
      {[](auto* o) { o->stall_iterations = -1; }, "stall_iterations"},
      {[](auto* o) { o->stall_tolerance = 1.5; }, "stall_tolerance = 1.5"},
      {[](auto* o) { o->non_finite_margin = 0.0; }, "non_finite_margin"},
      {[](auto* o) { o->hyperparameter_starts = -1; }, "hyperparameter_starts"},
      {[](auto* o) { o->hyperparameter_searches = 0; }, "hyperparameter_searches"},
      {[](auto* o) { o->trust_region_initial_length = 0.0; },
       "trust_region_initial_length = 0"},
      {[](auto* o) { o->trust_region_max_length = 1.0; }, "trust_region_max_length = 1"},
      {[](auto* o) { o->trust_region_min_length = 1e-12; },
       "trust_region_min_length = 1e-12"},
      {[](auto* o) { o->trust_region_success_tolerance = 0; },
       "trust_region_success_tolerance = 0"},
      {[](auto* o) { o->trust_region_failure_tolerance = -1; },
       "trust_region_failure_tolerance = -1"},
      {[](auto* o) { o->trust_region_improvement = -1.0; }, "trust_region_improvement"},
      {[](auto* o) { o->trust_region_fit_factor = 0.5; }, "trust_region_fit_factor = 0.5"},
      {[](auto* o) { o->trust_region_max_points = 1; }, "trust_region_max_points = 1"},
  };
  std::string why;
  EXPECT_TRUE(BayesianOptimization::Options().IsValid(&why)) << why;
  EXPECT_TRUE(BayesianOptimization::Options::Paper().IsValid(&why)) << why;
  for (const Case& c : cases) {
    BayesianOptimization::Options o;
    c.spoil(&o);
    EXPECT_FALSE(o.IsValid(&why)) << c.field;
    EXPECT_THAT(why, HasSubstr(c.field));
  }
  // Estimate reports it, prefixed with the estimator's name.
  BayesianOptimization::Options bad;
  bad.kappa = -1.0;
  CountedProblem c =
      MakeProblem([](const std::vector<double>& p) { return -p[0] * p[0]; }, {-1.0},
                  {1.0}, {0.5}, {0});
  try {
    BayesianOptimization(bad).Estimate(c.problem, EstimatorOptions());
    FAIL() << "expected std::invalid_argument";
  } catch (const std::invalid_argument& e) {
    EXPECT_THAT(e.what(), HasSubstr("bo: kappa = -1"));
  }
}

TEST(BayesianOptimizationTest, PaperPresetHasTheToolboxSettings) {
  const BayesianOptimization::Options p = BayesianOptimization::Options::Paper();
  EXPECT_EQ(p.acquisition, BayesianOptimization::Acquisition::kUpperConfidenceBound);
  EXPECT_DOUBLE_EQ(p.kappa, 2.576);
  EXPECT_EQ(p.initial_points, 4);
  EXPECT_EQ(p.max_iterations, 45);
  EXPECT_FALSE(p.trust_region);
  EXPECT_FALSE(p.warp_outputs);
  // It runs all 45 iterations: 4 + 45 evaluations and one at the recommendation.
  CountedProblem c =
      MakeProblem([](const std::vector<double>& v) { return TwoPeaks(v[0]); }, {0.0},
                  {3.0}, {1.0}, {0});
  const EstimateResult r =
      BayesianOptimization(p).Estimate(c.problem, EstimatorOptions());
  EXPECT_EQ(r.summary.termination, TerminationType::kMaxIterations);
  EXPECT_EQ(r.summary.iterations, 45);
  EXPECT_EQ(r.summary.evaluations, 50);
}

TEST(BayesianOptimizationTest, DescribesItselfAndIsInTheFactory) {
  const BayesianOptimization bo;
  EXPECT_EQ(bo.name(), "bo");
  EXPECT_TRUE(bo.tolerates_noise());
  EXPECT_FALSE(bo.uses_gradient());
  EXPECT_EQ(MakeEstimator("bo")->name(), "bo");
  const std::vector<std::string> known = KnownEstimators();
  EXPECT_NE(std::find(known.begin(), known.end(), "bo"), known.end());
}

}  // namespace
}  // namespace glimpse
