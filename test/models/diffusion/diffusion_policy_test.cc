// Tests for models/diffusion/diffusion_policy.h on a small random network: the
// sampling temperature scales the draws exactly, 0 makes a decision independent of
// them, several samples a decision combine into their medoid or mean (against the
// samples planned one by one), an ensemble's models share a decision's samples, and a
// bad temperature, sample count or ensemble is refused.
#include "models/diffusion/diffusion_policy.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <initializer_list>
#include <limits>
#include <random>
#include <set>
#include <utility>
#include <vector>

#include "test/models/diffusion/small_diffusion_model.h"
#include "test/models/diffusion/unet_test_weights.h"

namespace glimpse {
namespace {

std::vector<ObservationFrame> History() {
  ObservationFrame f;
  f.state.position = Vec2(100.0, 120.0);
  f.goal = Vec2(600.0, 400.0);
  return {f, f};
}

std::vector<float> Normals(const DiffusionPolicy& policy, uint32_t seed, float scale = 1.0f) {
  std::mt19937 rng(seed);
  std::normal_distribution<float> normal;
  std::vector<float> z(policy.NormalsPerDecision());
  for (float& v : z) v = scale * normal(rng);
  return z;
}

std::vector<float> Decide(DiffusionPolicy& policy, const std::vector<float>& normals) {
  std::vector<float> actions(policy.ActionsSize());
  policy.Plan(History(), normals, actions);
  return actions;
}

TEST(DiffusionPolicyTest, TemperatureScalesEveryDraw) {
  // The hybrid sampler's DDPM steps use the draws after the first block too.
  DiffusionPolicy hot(SmallDiffusionModel(), "hybrid"), half(SmallDiffusionModel(), "hybrid", 0, 0.5);
  EXPECT_EQ(hot.temperature(), 1.0);
  // Temperature 0.5 on z is temperature 1 on 0.5 z, to the bit (0.5 is exact).
  EXPECT_EQ(Decide(half, Normals(half, 3)), Decide(hot, Normals(hot, 3, 0.5f)));
  EXPECT_NE(Decide(half, Normals(half, 3)), Decide(hot, Normals(hot, 3)));
}

TEST(DiffusionPolicyTest, TemperatureZeroIgnoresTheDraws) {
  DiffusionPolicy cold(SmallDiffusionModel(), "hybrid", 0, 0.0), hot(SmallDiffusionModel(), "hybrid");
  const std::vector<float> a = Decide(cold, Normals(cold, 1)), b = Decide(cold, Normals(cold, 2));
  EXPECT_EQ(a, b);
  // ... and is the decision from all-zero draws at any temperature.
  EXPECT_EQ(a, Decide(hot, std::vector<float>(hot.NormalsPerDecision(), 0.0f)));
  EXPECT_NE(Decide(hot, Normals(hot, 1)), Decide(hot, Normals(hot, 2)));
}

// In the agent and goal frames, moving and turning the whole scene turns the planned
// world displacements with it and leaves the turns (dpsi) alone; in the world frame it
// does not, so the check can fail.
TEST(DiffusionPolicyTest, AgentAndGoalFramePlansTurnWithTheScene) {
  std::vector<ObservationFrame> h = History();
  h[1].state.position = Vec2(103, 121);
  h[1].state.phi = h[1].state.psi = 0.3;
  for (ObservationFrame& f : h) f.detected = {{Vec2(130, 140), 10.0}};
  const double turn = -1.9;
  const LocalFrame by_turn(Vec2::Zero(), -turn);  // Rotate() turns by +turn
  std::vector<ObservationFrame> moved = h;
  for (ObservationFrame& f : moved) {
    f.state.position = by_turn.Rotate(f.state.position) + Vec2(20, -300);
    f.state.phi = f.state.psi = WrapAngle(f.state.psi + turn);
    f.goal = by_turn.Rotate(f.goal) + Vec2(20, -300);
    for (DetectedObstacle& o : f.detected) o.centre = by_turn.Rotate(o.centre) + Vec2(20, -300);
  }
  for (PolicyFrame frame : {PolicyFrame::kAgent, PolicyFrame::kGoal, PolicyFrame::kWorld}) {
    DiffusionModel m = SmallDiffusionModel();
    m.observation.frame = frame;
    DiffusionPolicy policy(m, "ddim-10");
    const std::vector<float> z = Normals(policy, 4);
    std::vector<float> a(policy.ActionsSize()), b(policy.ActionsSize());
    policy.Plan(h, z, a);
    policy.Plan(moved, z, b);
    double largest = 0;
    for (size_t i = 0; i < a.size(); i += 3) {
      const Vec2 expected = by_turn.Rotate(Vec2(a[i], a[i + 1]));
      largest = std::max({largest, std::abs(b[i] - expected.x()), std::abs(b[i + 1] - expected.y()),
                          std::abs(static_cast<double>(b[i + 2] - a[i + 2]))});
    }
    if (frame == PolicyFrame::kWorld) EXPECT_GT(largest, 0.05);
    else EXPECT_LT(largest, 1e-3) << PolicyFrameName(frame);
  }
}

TEST(DiffusionPolicyTest, PlanBatchGivesEachDecisionItsOwnBits) {
  // Three decisions from different histories and draws, planned as one batch, equal
  // the three planned alone; at a temperature below 1 too (the scaled draws).
  // With 3 samples a decision too: each decision's samples share the batch; and for an
  // ensemble of two models, whose rows are gathered from two batches.
  struct Case {
    double temperature;
    int samples;
    bool ensemble;
  };
  for (const Case c : {Case{1.0, 1, false}, Case{0.5, 1, false}, Case{1.0, 3, false},
                       Case{1.0, 3, true}}) {
    const auto [temperature, samples, ensemble] = c;
    std::vector<DiffusionModel> models = {SmallDiffusionModel()};
    if (ensemble) {
      DiffusionModel other = SmallDiffusionModel();
      other.weights = RandomUnetWeights(other.unet, 19, 0.3f);
      models.push_back(other);
    }
    DiffusionPolicy policy(std::move(models), "hybrid", 0, temperature, samples,
                           DiffusionPolicy::Consensus::kMedoid, WeightPrecision::kFloat);
    std::vector<std::vector<ObservationFrame>> histories(3, History());
    histories[1][1].state.position = Vec2(300.0, 200.0);
    histories[1][1].detected = {{Vec2(320.0, 210.0), 10.0}};
    histories[2][0].state.psi = 0.7;
    histories[2][1].state.psi = 0.9;
    const size_t per = policy.NormalsPerDecision(), n = policy.ActionsSize();
    std::vector<float> normals;
    for (uint32_t seed : {4u, 5u, 6u}) {
      const std::vector<float> z = Normals(policy, seed);
      normals.insert(normals.end(), z.begin(), z.end());
    }
    const std::vector<std::span<const ObservationFrame>> spans(histories.begin(),
                                                               histories.end());
    std::vector<float> batched(3 * n), alone(n);
    policy.PlanBatch(spans, normals, batched);
    for (size_t i = 0; i < 3; ++i) {
      policy.Plan(histories[i], std::span(normals).subspan(i * per, per), alone);
      EXPECT_TRUE(std::equal(alone.begin(), alone.end(), batched.begin() + i * n))
          << "decision " << i << " temperature " << temperature << " samples " << samples
          << (ensemble ? " (ensemble)" : "");
    }
    EXPECT_FALSE(std::equal(batched.begin(), batched.begin() + n, batched.begin() + n));
    EXPECT_THROW(policy.PlanBatch({}, {}, {}), std::invalid_argument);
  }
}

// The K plans of a K-sample decision, each planned alone by a one-sample policy from
// its block of the draws: raw world units, and normalised as the network sees them.
struct SamplePlans {
  std::vector<std::vector<float>> raw, normalized;
};

SamplePlans PlanEachSample(const std::vector<float>& normals, int samples) {
  DiffusionPolicy single(SmallDiffusionModel(), "hybrid");
  const size_t per = single.NormalsPerDecision();
  EXPECT_EQ(normals.size(), samples * per);
  SamplePlans plans;
  for (int s = 0; s < samples; ++s) {
    const std::vector<float> block(normals.begin() + s * per, normals.begin() + (s + 1) * per);
    plans.raw.push_back(Decide(single, block));
    plans.normalized.push_back(plans.raw.back());
    single.model().normalizer.Normalize(plans.normalized.back());
  }
  return plans;
}

// Brute force: the plan with the least summed Euclidean distance to the others, in
// normalised units.
size_t Medoid(const SamplePlans& plans) {
  size_t best = 0;
  double best_total = 1e300;
  for (size_t s = 0; s < plans.normalized.size(); ++s) {
    double total = 0.0;
    for (const std::vector<float>& other : plans.normalized) {
      double d2 = 0.0;
      for (size_t j = 0; j < other.size(); ++j)
        d2 += std::pow(double(plans.normalized[s][j]) - other[j], 2);
      total += std::sqrt(d2);
    }
    if (total < best_total) best_total = total, best = s;
  }
  return best;
}

TEST(DiffusionPolicyTest, HalfWeightsPlanAsTheModelWithRoundedWeights) {
  // The policy's precision reaches its network: a decision with half weights is, to
  // the bit, the float decision of the model whose convolution weights were rounded.
  DiffusionModel rounded = SmallDiffusionModel();
  rounded.weights = RoundConvolutionWeightsToHalf(rounded.weights);
  DiffusionPolicy half(SmallDiffusionModel(), "hybrid", 0, 1.0, 1,
                       DiffusionPolicy::Consensus::kMedoid, WeightPrecision::kHalf),
      as_float(rounded, "hybrid"), exact(SmallDiffusionModel(), "hybrid");
  EXPECT_EQ(half.precision(), WeightPrecision::kHalf);
  EXPECT_EQ(exact.precision(), WeightPrecision::kFloat);
  const std::vector<float> normals = Normals(half, 5);
  EXPECT_EQ(Decide(half, normals), Decide(as_float, normals));
  EXPECT_NE(Decide(half, normals), Decide(exact, normals));
}

TEST(DiffusionPolicyTest, MedoidIsTheDrawnPlanNearestTheOthers) {
  constexpr int kSamples = 5;
  DiffusionPolicy policy(SmallDiffusionModel(), "hybrid", 0, 1.0, kSamples,
                         DiffusionPolicy::Consensus::kMedoid);
  EXPECT_EQ(policy.NormalsPerDecision(), kSamples * policy.NormalsPerSample());
  std::set<size_t> chosen;
  for (uint32_t seed : {7u, 9u, 11u, 13u, 15u, 17u}) {
    const std::vector<float> normals = Normals(policy, seed);
    const SamplePlans plans = PlanEachSample(normals, kSamples);
    const size_t best = Medoid(plans);
    // The decision is that drawn plan, bit for bit.
    EXPECT_EQ(Decide(policy, normals), plans.raw[best]) << "seed " << seed;
    chosen.insert(best);
  }
  // Not always the same index: the choice depends on the plans, not their order.
  EXPECT_GT(chosen.size(), 1u);
}

TEST(DiffusionPolicyTest, MeanAveragesTheDrawnPlans) {
  constexpr int kSamples = 4;
  DiffusionPolicy policy(SmallDiffusionModel(), "hybrid", 0, 1.0, kSamples,
                         DiffusionPolicy::Consensus::kMean);
  const std::vector<float> normals = Normals(policy, 8);
  const SamplePlans plans = PlanEachSample(normals, kSamples);
  // Unnormalising is affine per dimension, so the mean of the raw plans is the
  // unnormalised mean of the normalised ones (to float rounding).
  const std::vector<float> mean = Decide(policy, normals);
  ASSERT_EQ(mean.size(), plans.raw[0].size());
  bool differs_from_every_sample = true;
  for (size_t j = 0; j < mean.size(); ++j) {
    double sum = 0.0;
    for (const std::vector<float>& p : plans.raw) sum += p[j];
    EXPECT_NEAR(mean[j], sum / kSamples, 1e-4 * (1.0 + std::abs(sum)));
  }
  for (const std::vector<float>& p : plans.raw) differs_from_every_sample &= p != mean;
  EXPECT_TRUE(differs_from_every_sample);
}

// A second small model for ensembles: other weights, a normaliser of other ranges.
DiffusionModel OtherSmallDiffusionModel() {
  DiffusionModel m = SmallDiffusionModel();
  m.weights = RandomUnetWeights(m.unet, 19, 0.3f);
  m.normalizer = ActionNormalizer({-1.5, -1, -0.2}, {0.5, 3, 0.05});
  return m;
}

std::vector<DiffusionModel> Models(std::initializer_list<DiffusionModel> models) {
  return std::vector<DiffusionModel>(models);
}

TEST(DiffusionPolicyTest, AnEnsembleOfOneModelTwiceIsThatModel) {
  // Samples 0, 2 from the first copy and 1, 3 from the second are the four samples of
  // the model alone, to the bit, so the consensus is too: the rows reach their draws
  // and their places.
  for (auto consensus : {DiffusionPolicy::Consensus::kMedoid, DiffusionPolicy::Consensus::kMean}) {
    DiffusionPolicy alone(SmallDiffusionModel(), "hybrid", 0, 1.0, 4, consensus),
        twice(Models({SmallDiffusionModel(), SmallDiffusionModel()}), "hybrid", 0, 1.0, 4,
              consensus, WeightPrecision::kFloat);
    EXPECT_EQ(twice.models(), 2);
    EXPECT_EQ(twice.NormalsPerDecision(), alone.NormalsPerDecision());
    for (uint32_t seed : {3u, 4u}) {
      const std::vector<float> normals = Normals(alone, seed);
      EXPECT_EQ(Decide(twice, normals), Decide(alone, normals)) << "seed " << seed;
    }
  }
}

TEST(DiffusionPolicyTest, AnEnsembleTakesItsConsensusOverEveryModelsSamples) {
  // Sample s is model s % 2's plan from the s-th block of draws, planned alone by a
  // one-model policy; the ensemble's mean and medoid are those plans' (the second
  // model's normaliser differs, so its plans pass through the first's units: float
  // rounding only).
  const DiffusionModel a = SmallDiffusionModel(), b = OtherSmallDiffusionModel();
  DiffusionPolicy only_a(a, "hybrid"), only_b(b, "hybrid");
  const size_t per = only_a.NormalsPerDecision();
  for (auto consensus : {DiffusionPolicy::Consensus::kMean, DiffusionPolicy::Consensus::kMedoid}) {
    constexpr int kSamples = 3;
    DiffusionPolicy ensemble(Models({a, b}), "hybrid", 0, 1.0, kSamples, consensus,
                             WeightPrecision::kFloat);
    for (uint32_t seed : {21u, 22u, 23u}) {
      const std::vector<float> normals = Normals(ensemble, seed);
      SamplePlans plans;
      for (int s = 0; s < kSamples; ++s) {
        const std::vector<float> block(normals.begin() + s * per, normals.begin() + (s + 1) * per);
        plans.raw.push_back(Decide(s % 2 == 0 ? only_a : only_b, block));
        plans.normalized.push_back(plans.raw.back());
        a.normalizer.Normalize(plans.normalized.back());
      }
      const std::vector<float> decided = Decide(ensemble, normals);
      std::vector<float> expected = plans.raw[Medoid(plans)];
      if (consensus == DiffusionPolicy::Consensus::kMean)
        for (size_t j = 0; j < expected.size(); ++j)
          expected[j] = (plans.raw[0][j] + plans.raw[1][j] + plans.raw[2][j]) / 3.0f;
      for (size_t j = 0; j < expected.size(); ++j)
        EXPECT_NEAR(decided[j], expected[j], 1e-4 * (1.0 + std::abs(expected[j])))
            << "seed " << seed << " element " << j;
      // Not simply the first model's decision.
      DiffusionPolicy a_alone(a, "hybrid", 0, 1.0, kSamples, consensus);
      EXPECT_NE(decided, Decide(a_alone, normals)) << "seed " << seed;
    }
  }
}

TEST(DiffusionPolicyTest, RejectsAnEnsembleThatCannotShareADecision) {
  auto refused = [](std::vector<DiffusionModel> models, int samples, const char* what) {
    try {
      DiffusionPolicy(std::move(models), "hybrid", 0, 1.0, samples,
                      DiffusionPolicy::Consensus::kMedoid, WeightPrecision::kFloat);
      ADD_FAILURE() << "accepted an ensemble; expected a refusal naming " << what;
    } catch (const std::invalid_argument& e) {
      EXPECT_THAT(e.what(), ::testing::HasSubstr(what));
    }
  };
  refused({}, 1, "no model");
  refused(Models({SmallDiffusionModel(), OtherSmallDiffusionModel()}), 1,
          "each model draws at least one plan");
  DiffusionModel more_obstacles = SmallDiffusionModel();
  more_obstacles.observation.max_obstacles = 2;
  more_obstacles.unet.cond_dim = more_obstacles.observation.cond_dim();
  more_obstacles.weights = RandomUnetWeights(more_obstacles.unet, 7, 0.3f);
  refused(Models({SmallDiffusionModel(), more_obstacles}), 2, "model 1 of the ensemble differs");
  refused(Models({SmallDiffusionModel(), more_obstacles}), 2, "observation encoding");
  DiffusionModel other_stride = SmallDiffusionModel();
  other_stride.policy.action_stride = 2;
  refused(Models({SmallDiffusionModel(), SmallDiffusionModel(), other_stride}), 3,
          "model 2 of the ensemble differs from model 0 in its policy settings");
}

TEST(DiffusionPolicyTest, RejectsABadSampleCountOrConsensus) {
  for (int samples : {0, -2}) {
    try {
      DiffusionPolicy(SmallDiffusionModel(), "hybrid", 0, 1.0, samples);
      ADD_FAILURE() << "accepted samples " << samples;
    } catch (const std::invalid_argument& e) {
      EXPECT_THAT(e.what(), ::testing::HasSubstr("samples"));
    }
  }
  EXPECT_EQ(ConsensusFromName("mean"), DiffusionPolicy::Consensus::kMean);
  EXPECT_EQ(ConsensusFromName("medoid"), DiffusionPolicy::Consensus::kMedoid);
  EXPECT_STREQ(ConsensusName(ConsensusFromName("mean")), "mean");
  EXPECT_THROW(ConsensusFromName("median"), std::invalid_argument);
}

TEST(DiffusionPolicyTest, RejectsABadTemperature) {
  for (double t : {-0.1, std::numeric_limits<double>::quiet_NaN(),
                   std::numeric_limits<double>::infinity()}) {
    try {
      DiffusionPolicy(SmallDiffusionModel(), "hybrid", 0, t);
      ADD_FAILURE() << "accepted temperature " << t;
    } catch (const std::invalid_argument& e) {
      EXPECT_THAT(e.what(), ::testing::HasSubstr("temperature"));
    }
  }
}

}  // namespace
}  // namespace glimpse
