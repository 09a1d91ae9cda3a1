// Tests for models/diffusion/diffusion_policy.h on a small random network: the
// sampling temperature scales the draws exactly, 0 makes a decision independent of
// them, and a bad temperature is refused.
#include "models/diffusion/diffusion_policy.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include "test/models/diffusion/small_diffusion_model.h"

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

// In the agent frame, moving and turning the whole scene turns the planned world
// displacements with it and leaves the turns (dpsi) alone; in the world frame it does
// not, so the check can fail.
TEST(DiffusionPolicyTest, AgentFramePlansTurnWithTheScene) {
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
  for (PolicyFrame frame : {PolicyFrame::kAgent, PolicyFrame::kWorld}) {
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
    if (frame == PolicyFrame::kAgent) EXPECT_LT(largest, 1e-3);
    else EXPECT_GT(largest, 0.05);
  }
}

TEST(DiffusionPolicyTest, PlanBatchGivesEachDecisionItsOwnBits) {
  // Three decisions from different histories and draws, planned as one batch, equal
  // the three planned alone; at a temperature below 1 too (the scaled draws).
  for (double temperature : {1.0, 0.5}) {
    DiffusionPolicy policy(SmallDiffusionModel(), "hybrid", 0, temperature);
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
          << "decision " << i << " temperature " << temperature;
    }
    EXPECT_FALSE(std::equal(batched.begin(), batched.begin() + n, batched.begin() + n));
    EXPECT_THROW(policy.PlanBatch({}, {}, {}), std::invalid_argument);
  }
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
