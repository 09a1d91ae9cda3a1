// Tests for inference/trajectory_likelihood.h: the engine against a brute-force
// likelihood written from the model's definition, its Monte Carlo path, determinism
// across thread counts, the location of its maximum, and its misuse errors.
#include "inference/trajectory_likelihood.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <memory>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "models/agent_model.h"
#include "models/policy.h"
#include "test/inference/small_paper_dataset.h"

namespace glimpse {
namespace {

using ::testing::HasSubstr;

// Engine vs brute force: the same sums in a different order and with hoisted constants.
constexpr double kRelativeTolerance = 1e-9;
// Steps with more obstacles of q > 0 than this are not enumerated by the brute force.
constexpr int kMaxBruteForceObstacles = 10;
constexpr double kMonteCarloStandardErrors = 4.0;

// ---------------------------------------------------------------------------------
// Data.

std::shared_ptr<const Dataset> Simulate(const ActionNoise& noise, int trajectories,
                                        uint64_t seed) {
  return testing::SmallPaperDataset({.r_obs = 40.0, .theta_obs = 0.5, .p_obs = 0.7,
                                     .trajectories = trajectories, .max_steps = 400,
                                     .seed = seed, .threads = 2, .noise = noise});
}

// Noise-free, as in the paper (scored with DefaultScoringNoise).
std::shared_ptr<const Dataset> NoiseFreeData() {
  static const auto data = Simulate(ActionNoise{}, 5, 21);
  return data;
}

// Generated with Gaussian action noise (scored with that noise).
std::shared_ptr<const Dataset> NoisyData() {
  static const auto data = [] {
    ActionNoise noise;
    noise.sigma = {0.02, 0.002, 0.0};
    return Simulate(noise, 5, 22);
  }();
  return data;
}

// The noisy data with obstacles that move, bouncing and replayed from a log, and a step
// of h = 0.5: the likelihood must place every obstacle where it is at time t h (not at
// step t, nor at its start). The states were simulated around static obstacles, which
// does not matter here: engine and brute force score the same data.
std::shared_ptr<const Dataset> MovingData() {
  static const auto data = [] {
    Dataset d = *NoisyData();
    d.info.h = 0.5;
    for (Trajectory& traj : d.trajectories) {
      std::vector<Obstacle>& obstacles = traj.world.obstacles;
      for (size_t k = 0; k < obstacles.size(); ++k) {
        const Vec2 c = obstacles[k].CentreAt(0.0);
        const double r = obstacles[k].radius();
        if (k % 3 == 0) {
          obstacles[k] = Obstacle::ConstantVelocity(c, Vec2(0.3 - 0.02 * k, 0.1 + 0.01 * k), r,
                                                    traj.world.bounds);
        } else if (k % 3 == 1) {
          std::vector<Vec2> track;
          for (int f = 0; f < 400; ++f) track.push_back(c + Vec2(0.2 * f, 5.0 * std::sin(0.05 * f)));
          obstacles[k] = Obstacle::Replayed(std::move(track), 0.7, r);
        }
      }
    }
    return std::make_shared<const Dataset>(std::move(d));
  }();
  return data;
}

const std::vector<double> kTruth = {40.0, 0.5, 0.7};
const std::vector<double> kLower = {20.0, 0.25, 0.3};
const std::vector<double> kUpper = {70.0, 1.0, 1.0};

LikelihoodOptions Options(int threads = 2) {
  LikelihoodOptions options;
  options.threads = threads;
  return options;
}

TrajectoryLikelihood MakeEngine(std::shared_ptr<const Dataset> data,
                                const LikelihoodOptions& options = Options(),
                                const std::vector<double>& lower = kLower,
                                const std::vector<double>& upper = kUpper) {
  return TrajectoryLikelihood(std::move(data), PaperAgentModel(), lower, upper, options);
}

// ---------------------------------------------------------------------------------
// The brute force: log p(trajectory) = sum_t log sum_z O(z | x_t) pi(u_t | x_t, z), with
// z ranging over every subset of the world's obstacles of q > 0 (not only the engine's
// candidates), O from its definition and pi from ActionNoise::LogDensity of the
// policy's action. nullopt when a step has more than kMaxBruteForceObstacles.

std::optional<double> BruteForceLogLikelihood(const Dataset& data, const AgentModel& model,
                                              const ActionNoise& scoring,
                                              const std::vector<double>& params,
                                              size_t trajectory) {
  const auto detection = model.observation->Bind(params);
  const Trajectory& traj = data.trajectories[trajectory];
  const int dim = model.dynamics->action_dim();
  double total = 0.0;
  for (size_t t = 0; t + 1 < traj.states.size(); ++t) {
    const AgentState& x = traj.states[t];
    const Action u = model.dynamics->RecoverAction(x, traj.states[t + 1], data.info.h);
    const PolicyContext context{traj.world.goal, t * data.info.h};
    const LocalFrame frame(x.position, x.psi);
    std::vector<double> q;
    std::vector<DetectedObstacle> visible;
    for (const Obstacle& o : traj.world.obstacles) {
      const Vec2 c = o.CentreAt(context.time);
      const Vec2 local = frame(c);
      const double qk = detection->Probability(MakeSensedObstacle(local.x(), local.y(), o.radius()));
      if (qk > 0.0) {
        q.push_back(qk);
        visible.push_back({c, o.radius()});
      }
    }
    if (static_cast<int>(q.size()) > kMaxBruteForceObstacles) return std::nullopt;
    std::vector<double> terms;
    for (uint64_t z = 0; z < (uint64_t{1} << q.size()); ++z) {
      double log_o = 0.0;
      std::vector<DetectedObstacle> detected;
      for (size_t k = 0; k < q.size(); ++k) {
        const bool in = (z >> k) & 1;
        log_o += std::log(in ? q[k] : 1.0 - q[k]);
        if (in) detected.push_back(visible[k]);
      }
      terms.push_back(log_o + scoring.LogDensity(u, model.policy->Act(x, context, detected), dim));
    }
    double best = -std::numeric_limits<double>::infinity();
    for (double term : terms) best = std::max(best, term);
    double sum = 0.0;
    for (double term : terms) sum += std::exp(term - best);
    total += best + std::log(sum);
  }
  return total;
}

void ExpectMatchesBruteForce(const TrajectoryLikelihood& engine, const ActionNoise& scoring,
                             const std::vector<double>& params) {
  const LikelihoodResult r = engine.Evaluate(params);
  const Dataset& data = engine.data();
  EXPECT_EQ(r.monte_carlo_steps, 0u);
  EXPECT_EQ(r.non_finite_steps, 0u);
  EXPECT_EQ(r.standard_error, 0.0);
  EXPECT_EQ(r.exact_steps + r.constant_steps, data.num_steps());
  size_t compared = 0;
  double compared_sum = 0.0, engine_sum = 0.0;
  for (size_t i = 0; i < data.trajectories.size(); ++i) {
    const auto brute = BruteForceLogLikelihood(data, engine.model(), scoring, params, i);
    if (!brute) continue;
    ++compared;
    EXPECT_NEAR(r.per_trajectory[i], *brute, kRelativeTolerance * std::abs(*brute))
        << "trajectory " << i << " at (" << params[0] << ", " << params[1] << ", " << params[2] << ")";
    compared_sum += *brute;
    engine_sum += r.per_trajectory[i];
  }
  EXPECT_GE(compared, data.trajectories.size() - 1) << "too few trajectories enumerable";
  if (compared == data.trajectories.size()) {
    EXPECT_NEAR(r.log_likelihood, compared_sum, kRelativeTolerance * std::abs(compared_sum));
  }
}

std::string EvaluateError(const TrajectoryLikelihood& engine, const std::vector<double>& params) {
  try {
    engine.Evaluate(params);
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "(no error)";
}

const std::vector<std::vector<double>> kParameterVectors = {
    kTruth, {30.0, 0.4, 0.5}, {60.0, 0.9, 0.95}, {25.0, 0.3, 1.0}, {70.0, 1.0, 0.3},
    {20.0, 0.25, 0.3}, {45.5, 0.61, 0.77}};

// ---------------------------------------------------------------------------------
// (a) Exact engine vs brute force.

TEST(TrajectoryLikelihoodTest, NoiseFreeDataMatchesBruteForce) {
  const auto engine = MakeEngine(NoiseFreeData());
  // Noise-free data are scored with the default scoring noise.
  EXPECT_EQ(engine.scoring_noise().sigma, DefaultScoringNoise().sigma);
  for (const auto& params : kParameterVectors) ExpectMatchesBruteForce(engine, DefaultScoringNoise(), params);
}

TEST(TrajectoryLikelihoodTest, NoisyDataMatchesBruteForce) {
  const auto engine = MakeEngine(NoisyData());
  // Noisy data are scored with the noise they were generated with.
  ActionNoise expected;
  // An entry the data were generated without noise on is scored with the default.
  expected.sigma = {0.02, 0.002, DefaultScoringNoise().sigma[2]};
  EXPECT_EQ(engine.scoring_noise().sigma, expected.sigma);
  for (const auto& params : kParameterVectors) ExpectMatchesBruteForce(engine, expected, params);
}

TEST(TrajectoryLikelihoodTest, MovingObstaclesAndAStepOfHalfMatchBruteForce) {
  const auto engine = MakeEngine(MovingData());
  for (const auto& p : kParameterVectors) ExpectMatchesBruteForce(engine, engine.scoring_noise(), p);
  // The moves matter: the same states with the obstacles held at their starts score
  // differently, so a likelihood that ignored the motion would not pass the above.
  Dataset still = *MovingData();
  for (size_t i = 0; i < still.trajectories.size(); ++i)
    still.trajectories[i].world = NoisyData()->trajectories[i].world;
  const auto still_engine = MakeEngine(std::make_shared<const Dataset>(std::move(still)));
  EXPECT_GT(std::abs(still_engine.Evaluate(kTruth).log_likelihood -
                     engine.Evaluate(kTruth).log_likelihood),
            1.0);
}

TEST(TrajectoryLikelihoodTest, ScoringNoiseWithLapseMatchesBruteForce) {
  LikelihoodOptions options = Options();
  options.scoring_noise.sigma = {0.01, 0.001, 0.0};
  options.scoring_noise.lapse = 0.05;
  const auto engine = MakeEngine(NoisyData(), options);
  for (const auto& params : kParameterVectors)
    ExpectMatchesBruteForce(engine, options.scoring_noise, params);
}

TEST(TrajectoryLikelihoodTest, UntabledStepsMatchBruteForce) {
  // A wide box with a small table limit: most steps with candidates have more than K of
  // them and are scored live; small cones keep the active ones within K, so the
  // marginal is still exact.
  LikelihoodOptions options = Options();
  options.max_exact_candidates = 4;
  const auto engine = MakeEngine(NoiseFreeData(), options, {10.0, 0.1, 0.3}, {125.0, 1.25, 1.0});
  ASSERT_GT(engine.cache().live_steps, 0u);
  for (const auto& params : {std::vector<double>{25.0, 0.3, 0.7}, std::vector<double>{40.0, 0.5, 0.7}})
    ExpectMatchesBruteForce(engine, DefaultScoringNoise(), params);
}

TEST(TrajectoryLikelihoodTest, RestrictedEngineAgreesInsideItsBox) {
  const auto full = MakeEngine(NoisyData());
  const std::vector<double> lower = {30.0, 0.4, 0.6}, upper = {50.0, 0.6, 0.8};
  const auto restricted = full.Restricted(lower, upper);
  EXPECT_EQ(restricted.lower(), lower);
  EXPECT_EQ(restricted.upper(), upper);
  // Candidates the smaller box cannot detect are gone.
  EXPECT_LT(restricted.cache().candidates.size(), full.cache().candidates.size());
  std::mt19937_64 rng(6);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  for (int trial = 0; trial < 10; ++trial) {
    std::vector<double> params(3);
    for (int k = 0; k < 3; ++k) params[k] = lower[k] + (upper[k] - lower[k]) * unit(rng);
    if (trial == 0) params = lower;
    if (trial == 1) params = upper;
    const auto a = full.Evaluate(params), b = restricted.Evaluate(params);
    EXPECT_NEAR(b.log_likelihood, a.log_likelihood, kRelativeTolerance * std::abs(a.log_likelihood));
    for (size_t i = 0; i < a.per_trajectory.size(); ++i)
      EXPECT_NEAR(b.per_trajectory[i], a.per_trajectory[i],
                  kRelativeTolerance * std::abs(a.per_trajectory[i]))
          << "trajectory " << i;
  }
}

TEST(TrajectoryLikelihoodTest, RestrictedEngineStaysInsideItsBoxes) {
  const auto full = MakeEngine(NoisyData());
  try {
    full.Restricted({30.0, 0.2, 0.6}, {50.0, 0.6, 0.8});  // theta_obs below the full box
    FAIL() << "a box outside the engine's was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_THAT(std::string(e.what()), HasSubstr("theta_obs"));
  }
  const auto restricted = full.Restricted({30.0, 0.4, 0.6}, {50.0, 0.6, 0.8});
  EXPECT_THAT(EvaluateError(restricted, {55.0, 0.5, 0.7}), HasSubstr("r_obs"));
}

// ---------------------------------------------------------------------------------
// (b) Monte Carlo vs exact.

void ExpectMonteCarloAgrees(std::shared_ptr<const Dataset> data, const std::vector<double>& params) {
  const auto exact = MakeEngine(data).Evaluate(params);
  LikelihoodOptions options = Options();
  options.force_monte_carlo = true;
  options.monte_carlo_draws = 4096;
  options.seed = 5;
  const auto mc = MakeEngine(data, options).Evaluate(params);
  EXPECT_GT(mc.monte_carlo_steps, 0u);
  EXPECT_GT(mc.standard_error, 0.0);
  EXPECT_NEAR(mc.log_likelihood, exact.log_likelihood,
              kMonteCarloStandardErrors * mc.standard_error)
      << "standard error " << mc.standard_error;
}

TEST(TrajectoryLikelihoodTest, MonteCarloAgreesWithExactOnNoiseFreeData) {
  ExpectMonteCarloAgrees(NoiseFreeData(), kTruth);
}

TEST(TrajectoryLikelihoodTest, MonteCarloAgreesWithExactOnNoisyData) {
  ExpectMonteCarloAgrees(NoisyData(), kTruth);
  ExpectMonteCarloAgrees(NoisyData(), {45.0, 0.6, 0.6});
}

// ---------------------------------------------------------------------------------
// (c) Thread-count invariance.

void ExpectThreadInvariant(const LikelihoodOptions& base) {
  LikelihoodOptions one = base, two = base;
  one.threads = 1;
  two.threads = 2;
  const auto e1 = MakeEngine(NoisyData(), one), e2 = MakeEngine(NoisyData(), two);
  for (const auto& params : kParameterVectors) {
    const auto r1 = e1.Evaluate(params), r2 = e2.Evaluate(params);
    EXPECT_EQ(r1.log_likelihood, r2.log_likelihood);
    EXPECT_EQ(r1.standard_error, r2.standard_error);
    EXPECT_EQ(r1.per_trajectory, r2.per_trajectory);
    EXPECT_EQ(r1.per_trajectory_variance, r2.per_trajectory_variance);
  }
}

TEST(TrajectoryLikelihoodTest, ExactIsBitIdenticalOnOneAndTwoThreads) {
  ExpectThreadInvariant(Options());
}

TEST(TrajectoryLikelihoodTest, MonteCarloIsBitIdenticalOnOneAndTwoThreads) {
  LikelihoodOptions options = Options();
  options.force_monte_carlo = true;
  options.monte_carlo_draws = 256;
  ExpectThreadInvariant(options);
}

TEST(TrajectoryLikelihoodTest, MonteCarloDependsOnItsSeed) {
  LikelihoodOptions a = Options(), b = Options();
  a.force_monte_carlo = b.force_monte_carlo = true;
  a.seed = 1;
  b.seed = 2;
  EXPECT_NE(MakeEngine(NoisyData(), a).Evaluate(kTruth).log_likelihood,
            MakeEngine(NoisyData(), b).Evaluate(kTruth).log_likelihood);
}

// ---------------------------------------------------------------------------------
// (d) The truth beats slightly smaller and larger cones.

TEST(TrajectoryLikelihoodTest, TruthBeatsConesFivePercentOff) {
  for (const auto& data : {NoiseFreeData(), NoisyData()}) {
    const auto engine = MakeEngine(data);
    const double at_truth = engine.Evaluate(kTruth).log_likelihood;
    for (int k = 0; k < 2; ++k)
      for (double factor : {0.95, 1.05}) {
        std::vector<double> params = kTruth;
        params[k] *= factor;
        EXPECT_GT(at_truth, engine.Evaluate(params).log_likelihood)
            << (k == 0 ? "r_obs" : "theta_obs") << " x " << factor << " ("
            << (data == NoiseFreeData() ? "noise-free" : "noisy") << " data)";
      }
  }
}

// ---------------------------------------------------------------------------------
// (e) Misuse.

TEST(TrajectoryLikelihoodTest, ParametersOutsideTheBoxAreNamed) {
  const auto engine = MakeEngine(NoiseFreeData());
  EXPECT_THAT(EvaluateError(engine, {80.0, 0.5, 0.7}), HasSubstr("r_obs"));
  EXPECT_THAT(EvaluateError(engine, {40.0, 0.2, 0.7}), HasSubstr("theta_obs"));
  EXPECT_THAT(EvaluateError(engine, {40.0, 0.5, 0.2}), HasSubstr("p_obs"));
  EXPECT_THAT(EvaluateError(engine, {40.0, std::nan(""), 0.7}), HasSubstr("theta_obs"));
  EXPECT_THAT(EvaluateError(engine, {40.0, 0.5}), HasSubstr("expected 3 parameters"));
  EXPECT_EQ(EvaluateError(engine, kUpper), "(no error)");
  EXPECT_EQ(EvaluateError(engine, kLower), "(no error)");
}

std::string ConstructionError(std::shared_ptr<const Dataset> data, const LikelihoodOptions& options,
                              const std::vector<double>& lower = kLower,
                              const std::vector<double>& upper = kUpper) {
  try {
    MakeEngine(std::move(data), options, lower, upper);
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(TrajectoryLikelihoodTest, EmptyDatasetIsAnError) {
  EXPECT_THAT(ConstructionError(std::make_shared<const Dataset>(), Options()),
              HasSubstr("no trajectories"));
  EXPECT_THAT(ConstructionError(nullptr, Options()), HasSubstr("no trajectories"));
}

TEST(TrajectoryLikelihoodTest, BadBoundsAndOptionsAreNamed) {
  EXPECT_THAT(ConstructionError(NoiseFreeData(), Options(), {20.0, 0.8, 0.3}, {70.0, 0.5, 1.0}),
              HasSubstr("theta_obs"));
  EXPECT_THAT(ConstructionError(NoiseFreeData(), Options(), {20.0, 0.3}, {70.0, 0.5}),
              HasSubstr("one entry per parameter"));
  LikelihoodOptions options = Options();
  options.monte_carlo_draws = 0;
  EXPECT_THAT(ConstructionError(NoiseFreeData(), options), HasSubstr("monte_carlo_draws"));
  options = Options();
  options.max_exact_candidates = 21;
  EXPECT_THAT(ConstructionError(NoiseFreeData(), options), HasSubstr("max_exact_candidates"));
  options = Options();
  options.threads = -1;
  EXPECT_THAT(ConstructionError(NoiseFreeData(), options), HasSubstr("threads"));
  // A box the model is not defined at, corner by corner: the profile sweeps every
  // point of it that Evaluate would have refused.
  EXPECT_THAT(ConstructionError(NoiseFreeData(), Options(), {20.0, 0.3, 0.3}, {70.0, 0.5, 1.5}),
              HasSubstr("upper corner: p_obs = 1.5"));
  EXPECT_THAT(ConstructionError(NoiseFreeData(), Options(), {20.0, 0.0, 0.3}, {70.0, 0.5, 1.0}),
              HasSubstr("lower corner: theta_obs"));
  options = Options();
  options.scoring_noise.lapse = 0.5;  // a requested noise with sigma = 0 cannot score
  EXPECT_THAT(ConstructionError(NoiseFreeData(), options), HasSubstr("sigma[0]"));
}

TEST(TrajectoryLikelihoodTest, NonFiniteStateIsReportedWithItsLocation) {
  Dataset data = *NoiseFreeData();
  data.trajectories[2].states[7].position.x() = std::nan("");
  // Step 6 is the first whose action (x_6 -> x_7) cannot be recovered.
  EXPECT_THAT(ConstructionError(std::make_shared<const Dataset>(data), Options()),
              HasSubstr("trajectory 2 step 6: non-finite"));
  data = *NoiseFreeData();
  data.trajectories[1].states[0].phi = std::numeric_limits<double>::infinity();
  EXPECT_THAT(ConstructionError(std::make_shared<const Dataset>(data), Options()),
              HasSubstr("trajectory 1 step 0: non-finite"));
}

// The reference policy, acting NaN whenever it detects something: a user's policy
// with a bug.
class NanWhenItSeesSomething final : public Policy {
 public:
  Action Act(const AgentState& state, const PolicyContext& context,
             std::span<const DetectedObstacle> detected) const override {
    Action u = reference_->Act(state, context, detected);
    if (!detected.empty()) u[1] = std::nan("");
    return u;
  }
  std::string name() const override { return reference_->name(); }

 private:
  std::shared_ptr<const Policy> reference_ = PaperAgentModel().policy;
};

// Once left in a table, where a NaN best subset marked the step untabled and every later
// step of the trajectory read its table at the wrong offset.
TEST(TrajectoryLikelihoodTest, APolicyThatActsNanIsNamedWithTheStep) {
  AgentModel model = PaperAgentModel();
  model.policy = std::make_shared<NanWhenItSeesSomething>();
  try {
    TrajectoryLikelihood(NoiseFreeData(), model, kLower, kUpper, Options());
    FAIL() << "a NaN action density was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_THAT(std::string(e.what()), HasSubstr("gives a NaN action density"));
    EXPECT_THAT(std::string(e.what()), ::testing::MatchesRegex(".*trajectory [0-9]+ step [0-9]+.*"));
  }
}

TEST(TrajectoryLikelihoodTest, DataThatMovedWithOtherDynamicsIsRefused) {
  Dataset data = *NoiseFreeData();
  data.info.dynamics = "displacement";  // what rollout --out records
  EXPECT_THAT(ConstructionError(std::make_shared<const Dataset>(data), Options()),
              HasSubstr("field 'dynamics' is 'displacement'"));
}

// ---------------------------------------------------------------------------------
// (f) Bookkeeping.

TEST(TrajectoryLikelihoodTest, PerTrajectorySumsToTheTotal) {
  for (const auto& options : {Options(), [] {
         LikelihoodOptions o = Options();
         o.force_monte_carlo = true;
         return o;
       }()}) {
    const auto engine = MakeEngine(NoisyData(), options);
    for (const auto& params : kParameterVectors) {
      const auto r = engine.Evaluate(params);
      ASSERT_EQ(r.per_trajectory.size(), engine.data().trajectories.size());
      double sum = 0.0, variance = 0.0;
      for (size_t i = 0; i < r.per_trajectory.size(); ++i) {
        sum += r.per_trajectory[i];
        variance += r.per_trajectory_variance[i];
      }
      EXPECT_NEAR(r.log_likelihood, sum, 1e-12 * std::abs(sum));
      EXPECT_NEAR(r.standard_error, std::sqrt(variance), 1e-12 * std::sqrt(variance));
      EXPECT_EQ(r.exact_steps + r.monte_carlo_steps + r.constant_steps, engine.data().num_steps());
    }
  }
}

TEST(TrajectoryLikelihoodTest, ConstantStepsDoNotDependOnTheParameters) {
  // Steps without a candidate anywhere in the box are constant terms: how many there
  // are is a property of the box, not of the parameters evaluated.
  const auto engine = MakeEngine(NoiseFreeData());
  const auto a = engine.Evaluate(kTruth), b = engine.Evaluate(std::vector<double>{65.0, 0.95, 0.9});
  EXPECT_EQ(a.constant_steps, b.constant_steps);
  EXPECT_GT(a.constant_steps, 0u);
  EXPECT_GT(a.exact_steps, 0u);
  EXPECT_EQ(a.method(), "exact enumeration");
}

}  // namespace
}  // namespace glimpse
