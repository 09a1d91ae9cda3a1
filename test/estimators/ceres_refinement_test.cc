// Tests for estimators/ceres_refinement.h (joint recovery from the box centre, option
// validation), estimators/chained_estimator.h through MakeEstimator (names, the
// evaluations of the two stages adding up, the first stage's estimate as the
// second's start) and the factory's and Estimate's errors.
#include "estimators/ceres_refinement.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "estimators/chained_estimator.h"
#include "estimators/observation_fit.h"
#include "models/agent_model.h"
#include "test/inference/small_paper_dataset.h"

namespace glimpse {
namespace {

using ::testing::HasSubstr;

// Recovery on an 8-trajectory dataset: relative for the cone, absolute for p_obs.
constexpr double kConeRelativeTolerance = 0.005;
constexpr double kDetectionTolerance = 0.05;
// Two evaluations of one log-likelihood that may sum in a different order.
constexpr double kSameValueRelativeTolerance = 1e-9;
// Evaluation budget of the chains: enough for every stage to do real work, small
// enough to keep the tests fast.
constexpr int kChainBudget = 400;

const std::vector<double> kTruth = {40.0, 0.45, 0.7};
const std::vector<double> kLower = {20.0, 0.25, 0.3};
const std::vector<double> kUpper = {70.0, 1.0, 1.0};

std::shared_ptr<const Dataset> Data(int trajectories, int max_steps, uint64_t seed) {
  return testing::SmallPaperDataset({.r_obs = kTruth[0], .theta_obs = kTruth[1],
                                     .p_obs = kTruth[2], .trajectories = trajectories,
                                     .max_steps = max_steps, .seed = seed});
}

std::shared_ptr<const Dataset> SmallData() {
  static const auto data = Data(8, 1500, 1);
  return data;
}

// For the chains: smaller still.
std::shared_ptr<const Dataset> TinyData() {
  static const auto data = Data(3, 600, 5);
  return data;
}

// One thread: the datasets are small, and a second thread only waits on a busy machine.
TrajectoryLikelihood MakeEngine(std::shared_ptr<const Dataset> data) {
  LikelihoodOptions options;
  options.threads = 1;
  return TrajectoryLikelihood(std::move(data), PaperAgentModel(), kLower, kUpper, options);
}

std::vector<double> BoxCentre() {
  std::vector<double> c(3);
  for (int k = 0; k < 3; ++k) c[k] = 0.5 * (kLower[k] + kUpper[k]);
  return c;
}

EstimationProblem JointProblem(const TrajectoryLikelihood& engine) {
  EstimationProblem p;
  p.objective = LikelihoodObjective(engine);
  p.names = {"r_obs", "theta_obs", "p_obs"};
  p.estimated = {0, 1, 2};
  p.lower = kLower;
  p.upper = kUpper;
  p.start = BoxCentre();
  p.likelihood = &engine;
  return p;
}

TEST(CeresRefinementTest, RecoversTheParametersFromTheBoxCentre) {
  const auto engine = MakeEngine(SmallData());
  const EstimateResult r = CeresRefinement().Estimate(JointProblem(engine), {});
  const std::string report = r.summary.FullReport();
  ASSERT_EQ(r.params.size(), 3u);
  EXPECT_NEAR(r.params[0], kTruth[0], kConeRelativeTolerance * kTruth[0]) << report;
  EXPECT_NEAR(r.params[1], kTruth[1], kConeRelativeTolerance * kTruth[1]) << report;
  EXPECT_NEAR(r.params[2], kTruth[2], kDetectionTolerance) << report;
  EXPECT_EQ(r.summary.estimator, "ceres");
  // The reported value is the hard likelihood at the estimate.
  const double at_estimate = engine.Evaluate(r.params).log_likelihood;
  EXPECT_NEAR(r.log_likelihood, at_estimate, kSameValueRelativeTolerance * std::abs(at_estimate));
  EXPECT_EQ(r.summary.final_value, r.log_likelihood);
  EXPECT_GT(r.log_likelihood, r.summary.initial_value);
  // One annealing stage per temperature: 0.02, 0.005, 0.00125, then 0.0005.
  EXPECT_EQ(r.summary.iterations, 4) << report;
  EXPECT_EQ(r.summary.trace.size(), 4u);
  EXPECT_THAT(r.summary.message, HasSubstr("exact sweeps on the hard likelihood"));
}

TEST(CeresRefinementTest, WithoutTheHardFinishStaysNearTheTruth) {
  const auto engine = MakeEngine(SmallData());
  CeresRefinement::Options o;
  o.finish_on_hard = false;
  const EstimationProblem problem = JointProblem(engine);
  const EstimateResult r = CeresRefinement(o).Estimate(problem, {});
  // The smooth optimum at the final temperature is within a few temperatures of it,
  // and it is what comes back, though the hard likelihood there is below the box
  // centre's (a few temperatures off the cone's cliff): without the hard finish the
  // smooth optimum is what was asked for. The value reported is the hard one there.
  EXPECT_NEAR(r.params[0], kTruth[0], 2.0 * kConeRelativeTolerance * kTruth[0]);
  EXPECT_NEAR(r.params[1], kTruth[1], 2.0 * kConeRelativeTolerance * kTruth[1]);
  EXPECT_NEAR(r.params[2], kTruth[2], kDetectionTolerance);
  EXPECT_THAT(r.summary.message, ::testing::Not(HasSubstr("exact sweeps")));
  EXPECT_EQ(r.log_likelihood, engine.Evaluate(r.params).log_likelihood);
  EXPECT_THAT(r.summary.message, ::testing::Not(HasSubstr("no better than the start")));
}

TEST(CeresRefinementTest, IsDeterministic) {
  const auto engine = MakeEngine(TinyData());
  const EstimateResult a = CeresRefinement().Estimate(JointProblem(engine), {});
  const EstimateResult b = CeresRefinement().Estimate(JointProblem(engine), {});
  EXPECT_EQ(a.params, b.params);
  EXPECT_EQ(a.log_likelihood, b.log_likelihood);
  EXPECT_EQ(a.summary.evaluations, b.summary.evaluations);
}

// EstimatorOptions::max_evaluations holds for the annealed stages, smooth and hard
// evaluations alike (unchecked, this dataset takes about 110); the budget is spent
// before the hard finish could start.
TEST(CeresRefinementTest, RespectsTheEvaluationBudget) {
  const auto engine = MakeEngine(TinyData());
  EstimatorOptions options;
  options.max_evaluations = 20;
  const EstimateResult r = CeresRefinement().Estimate(JointProblem(engine), options);
  EXPECT_LE(r.summary.evaluations, 20) << r.summary.FullReport();
  EXPECT_EQ(r.summary.termination, TerminationType::kMaxEvaluations);
}

// A stage the budget cuts off (its cost evaluation fails) keeps the best point it
// reached: Ceres leaves a FAILED stage's parameters where the stage started, so its
// trace point was the previous stage's to the bit.
TEST(CeresRefinementTest, AStageCutOffByTheBudgetKeepsItsProgress) {
  const auto engine = MakeEngine(SmallData());
  EstimationProblem problem = JointProblem(engine);
  problem.start = {45.0, 0.5, 0.6};
  EstimatorOptions options;
  options.max_evaluations = 25;  // the first stage converges, the second is cut off
  const EstimateResult r = CeresRefinement().Estimate(problem, options);
  const std::string report = r.summary.FullReport();
  EXPECT_THAT(r.summary.message, HasSubstr("T=0.005000: FAILURE (kept its best point)")) << report;
  ASSERT_EQ(r.summary.trace.size(), 2u) << report;
  EXPECT_NE(r.summary.trace[1].best_point, r.summary.trace[0].best_point) << report;
  EXPECT_EQ(r.summary.termination, TerminationType::kMaxEvaluations);
}

// One L-BFGS iteration per stage cannot reach the optimum from the box centre: the
// summary says the iterations ran out, not that it converged.
TEST(CeresRefinementTest, ReportsStagesThatRanOutOfIterations) {
  const auto engine = MakeEngine(SmallData());
  CeresRefinement::Options o;
  o.max_iterations_per_stage = 1;
  const EstimationProblem problem = JointProblem(engine);
  const EstimateResult r = CeresRefinement(o).Estimate(problem, {});
  const std::string report = r.summary.FullReport();
  EXPECT_EQ(r.summary.termination, TerminationType::kMaxIterations) << report;
  EXPECT_THAT(r.summary.message, HasSubstr("max_iterations_per_stage = 1")) << report;
  EXPECT_THAT(r.summary.message, HasSubstr("NO_CONVERGENCE")) << report;
  EXPECT_GE(r.log_likelihood, r.summary.initial_value) << report;
}

// Every log-likelihood non-finite: the hard objective alone, and a dataset whose
// first action is ~1e163 noise standard deviations from anything the policy does, so
// that the hard and the smoothed likelihood are -inf everywhere.
TEST(CeresRefinementTest, ReportsFailureWhenEveryValueIsNonFinite) {
  const auto engine = MakeEngine(TinyData());
  EstimationProblem problem = JointProblem(engine);
  problem.objective = [](const std::vector<double>&) {
    return ObjectiveValue{-std::numeric_limits<double>::infinity(), 0.0};
  };
  const EstimateResult hard = CeresRefinement().Estimate(problem, {});
  EXPECT_EQ(hard.summary.termination, TerminationType::kFailure) << hard.summary.FullReport();
  EXPECT_THAT(hard.summary.message, HasSubstr("non-finite"));
  EXPECT_GT(hard.summary.non_finite_evaluations, 0);

  auto data = std::make_shared<Dataset>(*TinyData());
  data->trajectories[0].states[1].position.x() += 1e160;
  const auto bad = MakeEngine(data);
  ASSERT_EQ(bad.Evaluate(BoxCentre()).log_likelihood, -std::numeric_limits<double>::infinity());
  const EstimateResult r = CeresRefinement().Estimate(JointProblem(bad), {});
  EXPECT_EQ(r.summary.termination, TerminationType::kFailure) << r.summary.FullReport();
  EXPECT_THAT(r.summary.message, HasSubstr("every smoothed-likelihood evaluation was non-finite"));
  EXPECT_GT(r.summary.non_finite_evaluations, 0);
  EXPECT_EQ(r.summary.final_value, -std::numeric_limits<double>::infinity());
}

std::string WhyInvalid(const CeresRefinement::Options& o) {
  std::string why;
  EXPECT_FALSE(o.IsValid(&why));
  return why;
}

TEST(CeresRefinementTest, OptionsValidationNamesTheOption) {
  CeresRefinement::Options o;
  std::string why;
  EXPECT_TRUE(o.IsValid(&why));
  o.initial_temperature = 0.0;
  EXPECT_THAT(WhyInvalid(o), HasSubstr("initial_temperature"));
  o.initial_temperature = std::numeric_limits<double>::infinity();  // every stage at T = inf
  EXPECT_THAT(WhyInvalid(o), HasSubstr("initial_temperature"));
  o = {};
  o.final_temperature = 0.0;
  EXPECT_THAT(WhyInvalid(o), HasSubstr("final_temperature"));
  o = {};
  o.final_temperature = 2.0 * o.initial_temperature;
  EXPECT_THAT(WhyInvalid(o), HasSubstr("final_temperature"));
  o = {};
  o.anneal_factor = 1.0;
  EXPECT_THAT(WhyInvalid(o), HasSubstr("anneal_factor"));
  o = {};
  o.max_iterations_per_stage = 0;
  EXPECT_THAT(WhyInvalid(o), HasSubstr("max_iterations_per_stage"));
  // Estimate refuses them with the same message.
  const auto engine = MakeEngine(TinyData());
  try {
    CeresRefinement(o).Estimate(JointProblem(engine), {});
    FAIL() << "bad options were accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_THAT(std::string(e.what()), HasSubstr("ceres: max_iterations_per_stage"));
  }
}

TEST(CeresRefinementTest, RefusesAnEngineWithLiveSteps) {
  LikelihoodOptions options;
  options.threads = 1;
  options.max_exact_candidates = 2;
  const TrajectoryLikelihood engine(TinyData(), PaperAgentModel(), kLower, kUpper, options);
  ASSERT_GT(engine.cache().live_steps, 0u);
  try {
    CeresRefinement().Estimate(JointProblem(engine), {});
    FAIL() << "an engine with live steps was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_THAT(std::string(e.what()), HasSubstr("max_exact_candidates"));
  }
}

// ---------------------------------------------------------------------------------
// Chains through the factory.

EstimatorOptions Budget(int evaluations = kChainBudget, uint64_t seed = 3) {
  EstimatorOptions o;
  o.seed = seed;
  o.max_evaluations = evaluations;
  return o;
}

void ExpectChainAddsUp(const std::string& first, const std::string& second) {
  const std::string name = first + "+" + second;
  const auto chain = MakeEstimator(name);
  ASSERT_NE(dynamic_cast<const ChainedEstimator*>(chain.get()), nullptr) << name;
  EXPECT_EQ(chain->name(), name);
  EXPECT_TRUE(chain->needs_likelihood());
  const auto engine = MakeEngine(TinyData());
  const EstimationProblem problem = JointProblem(engine);
  const EstimatorOptions options = Budget();
  const EstimateResult r = chain->Estimate(problem, options);
  const std::string report = name + ": " + r.summary.FullReport();
  EXPECT_EQ(r.summary.estimator, name);

  // The stages run alone: the first from the problem, the second from its estimate
  // with what is left of the budget. Every stage is deterministic.
  const EstimateResult a = MakeChainStage(first, ChainRole::kGlobal)->Estimate(problem, options);
  EstimationProblem next = problem;
  next.start = a.params;
  const EstimateResult b =
      MakeChainStage(second, ChainRole::kLocal)
          ->Estimate(next, Budget(std::max(1, kChainBudget - a.summary.evaluations)));
  EXPECT_GE(r.summary.evaluations, a.summary.evaluations) << report;
  EXPECT_EQ(r.summary.evaluations, a.summary.evaluations + b.summary.evaluations) << report;
  EXPECT_EQ(r.summary.iterations, a.summary.iterations + b.summary.iterations) << report;
  EXPECT_EQ(r.summary.non_finite_evaluations,
            a.summary.non_finite_evaluations + b.summary.non_finite_evaluations);
  EXPECT_EQ(r.summary.trace.size(), a.summary.trace.size() + b.summary.trace.size());
  EXPECT_EQ(r.summary.initial_value, a.summary.initial_value);
  EXPECT_EQ(r.summary.termination, b.summary.termination);
  EXPECT_THAT(r.summary.message, HasSubstr(first + ": "));
  EXPECT_THAT(r.summary.message, HasSubstr("; then " + second + ": "));
  // The better of the two stages' estimates; the exact second stages never lose.
  EXPECT_EQ(r.log_likelihood, std::max(a.log_likelihood, b.log_likelihood)) << report;
  EXPECT_EQ(r.params, b.log_likelihood >= a.log_likelihood ? b.params : a.params);
  EXPECT_GE(r.log_likelihood, a.log_likelihood) << report;
  EXPECT_EQ(r.summary.final_value, r.log_likelihood);
  // The trace's evaluation counts continue from the first stage's.
  if (!b.summary.trace.empty()) {
    EXPECT_EQ(r.summary.trace.back().evaluations,
              a.summary.evaluations + b.summary.trace.back().evaluations);
  }
}

// A stage that returns a fixed point, for what the chain does with its results alone.
class FixedPoint final : public Estimator {
 public:
  FixedPoint(std::string name, double x) : name_(std::move(name)), x_(x) {}
  std::string name() const override { return name_; }
  bool uses_gradient() const override { return false; }
  bool tolerates_noise() const override { return true; }

 private:
  EstimateResult DoEstimate(const EstimationProblem& problem,
                            const EstimatorOptions&) const override {
    EstimateResult r;
    r.params = problem.start;
    r.params[0] = x_;
    r.log_likelihood = problem.objective(r.params).value;
    r.summary.evaluations = 1;
    r.summary.termination = TerminationType::kConverged;
    r.summary.message = "fixed";
    return r;
  }
  std::string name_;
  double x_;
};

// The chain keeps the first stage's estimate where the second ends lower, and says so
// (the summary is otherwise the second stage's, which did not produce the result).
TEST(ChainedEstimatorTest, KeepsTheFirstEstimateWhenTheSecondEndsLowerAndSaysSo) {
  EstimationProblem problem;
  problem.objective = [](const std::vector<double>& x) {
    return ObjectiveValue{-(x[0] - 1.0) * (x[0] - 1.0)};
  };
  problem.names = {"x"};
  problem.estimated = {0};
  problem.lower = {-5.0};
  problem.upper = {5.0};
  problem.start = {0.0};
  const ChainedEstimator chain(std::make_unique<FixedPoint>("near", 1.0),
                               std::make_unique<FixedPoint>("far", 3.0));
  const EstimateResult r = chain.Estimate(problem, {});
  EXPECT_EQ(r.params[0], 1.0);
  EXPECT_EQ(r.log_likelihood, 0.0);
  EXPECT_THAT(r.summary.message, HasSubstr("far ended lower, so near's estimate is kept"));
  const ChainedEstimator better(std::make_unique<FixedPoint>("far", 3.0),
                                std::make_unique<FixedPoint>("near", 1.0));
  const EstimateResult b = better.Estimate(problem, {});
  EXPECT_EQ(b.params[0], 1.0);
  EXPECT_THAT(b.summary.message, ::testing::Not(HasSubstr("is kept")));
}

TEST(ChainedEstimatorTest, CemThenCeresAddsUp) { ExpectChainAddsUp("cem", "ceres"); }

TEST(ChainedEstimatorTest, CemThenProfileAddsUp) { ExpectChainAddsUp("cem", "profile"); }

TEST(ChainedEstimatorTest, BoThenCeresAddsUp) {
  // Bayesian optimisation costs far more per evaluation: a smaller budget.
  const auto chain = MakeEstimator("bo+ceres");
  ASSERT_NE(dynamic_cast<const ChainedEstimator*>(chain.get()), nullptr);
  EXPECT_EQ(chain->name(), "bo+ceres");
  EXPECT_TRUE(chain->uses_gradient());
  EXPECT_FALSE(chain->tolerates_noise());
  const auto engine = MakeEngine(TinyData());
  const EstimationProblem problem = JointProblem(engine);
  constexpr int kBoBudget = 200;
  const EstimateResult a =
      MakeChainStage("bo", ChainRole::kGlobal)->Estimate(problem, Budget(kBoBudget));
  // Both paths of the chain, each for certain: a budget BO leaves room in (once 40,
  // which BO's trust region spent whole, so only the next path ran) ...
  ASSERT_LT(a.summary.evaluations, kBoBudget) << a.summary.FullReport();
  const EstimateResult r = chain->Estimate(problem, Budget(kBoBudget));
  EstimationProblem next = problem;
  next.start = a.params;
  const EstimateResult b =
      MakeChainStage("ceres", ChainRole::kLocal)
          ->Estimate(next, Budget(kBoBudget - a.summary.evaluations));
  EXPECT_GT(b.summary.evaluations, 0);
  EXPECT_EQ(r.summary.evaluations, a.summary.evaluations + b.summary.evaluations);
  EXPECT_EQ(r.log_likelihood, std::max(a.log_likelihood, b.log_likelihood));
  EXPECT_GE(r.log_likelihood, a.log_likelihood);
  EXPECT_THAT(r.summary.message, HasSubstr("then ceres: annealed L-BFGS"));
  // ... and one BO spends exactly: the chain stops after it.
  const EstimateResult spent = chain->Estimate(problem, Budget(a.summary.evaluations));
  EXPECT_EQ(spent.summary.evaluations, a.summary.evaluations);
  EXPECT_EQ(spent.summary.termination, TerminationType::kMaxEvaluations);
  EXPECT_EQ(spent.params, a.params);
  EXPECT_THAT(spent.summary.message, HasSubstr("ceres not run: the budget was spent"));
}

TEST(EstimatorFactoryTest, MakesEverySingleAndChainedName) {
  for (const std::string& name : KnownEstimators()) {
    const auto e = MakeEstimator(name);
    EXPECT_EQ(e->name(), name);
    EXPECT_EQ(dynamic_cast<const ChainedEstimator*>(e.get()), nullptr) << name;
  }
  EXPECT_TRUE(MakeEstimator("profile")->needs_likelihood());
  EXPECT_TRUE(MakeEstimator("ceres")->needs_likelihood());
  EXPECT_FALSE(MakeEstimator("cem")->needs_likelihood());
  EXPECT_FALSE(MakeEstimator("bo")->needs_likelihood());
  EXPECT_EQ(MakeEstimator("cem+bo")->name(), "cem+bo");
  EXPECT_FALSE(MakeEstimator("cem+bo")->needs_likelihood());
}

std::string FactoryError(const std::string& name) {
  try {
    MakeEstimator(name);
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(EstimatorFactoryTest, UnknownNamesListTheKnownEstimators) {
  for (const std::string name : {"cem+bogus", "bogus+cem", "a+b+c", "cem+profile+ceres", "cem+",
                                  "+cem", "", "CEM"}) {
    const std::string error = FactoryError(name);
    EXPECT_THAT(error, HasSubstr("unknown estimator '" + name + "'")) << name;
    for (const std::string& known : KnownEstimators()) EXPECT_THAT(error, HasSubstr(known)) << name;
    EXPECT_THAT(error, HasSubstr("two joined by '+'")) << name;
  }
}

TEST(EstimatorFactoryTest, EstimatorsThatNeedTheEngineSaySo) {
  const auto engine = MakeEngine(TinyData());
  EstimationProblem problem = JointProblem(engine);
  problem.likelihood = nullptr;
  for (const std::string name : {"profile", "ceres", "cem+profile", "cem+ceres", "bo+ceres"}) {
    try {
      MakeEstimator(name)->Estimate(problem, Budget());
      FAIL() << name << " ran without its engine";
    } catch (const std::invalid_argument& e) {
      EXPECT_THAT(std::string(e.what()), HasSubstr(name + ": needs the likelihood engine")) << name;
      EXPECT_THAT(std::string(e.what()), HasSubstr("EstimationProblem::likelihood")) << name;
    }
  }
  // Those that do not need it run without it.
  const EstimateResult r = MakeEstimator("cem")->Estimate(problem, Budget(200));
  EXPECT_GT(r.summary.evaluations, 0);
}

}  // namespace
}  // namespace glimpse
