#include "models/diffusion/noise_schedule.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

namespace glimpse {
namespace {

using ::testing::HasSubstr;
constexpr double kTol = 1e-12;

double Abar(double s) {  // Nichol & Dhariwal's f(s) / f(0), written out again
  const double c = std::cos((s / 100 + 0.008) / 1.008 * std::numbers::pi / 2);
  const double c0 = std::cos(0.008 / 1.008 * std::numbers::pi / 2);
  return c * c / (c0 * c0);
}

TEST(NoiseScheduleTest, SquaredCosineBetasByHand) {
  const NoiseSchedule s(100);
  EXPECT_EQ(s.num_steps(), 100);
  // beta_0 = 1 - f(1)/f(0); the product of alphas telescopes to f(t+1)/f(0).
  EXPECT_NEAR(s.beta(0), 1.0 - Abar(1), kTol);
  EXPECT_NEAR(s.alpha_bar(0), Abar(1), kTol);
  EXPECT_NEAR(s.alpha_bar(49), Abar(50), 1e-10);
  EXPECT_DOUBLE_EQ(s.beta(99), 0.999);      // the cap
  EXPECT_DOUBLE_EQ(s.alpha_bar(-1), 1.0);
  for (int t = 1; t < 100; ++t) EXPECT_LT(s.alpha_bar(t), s.alpha_bar(t - 1));
}

TEST(NoiseScheduleTest, DdpmStepByHand) {
  const NoiseSchedule s(100);
  const int t = 40;
  const float x = 0.3f, e = -0.7f, z = 1.1f;
  const double ab = s.alpha_bar(t), abp = s.alpha_bar(t - 1), b = s.beta(t);
  const double x0 = std::clamp((x - std::sqrt(1 - ab) * e) / std::sqrt(ab), -1.0, 1.0);
  const double mean = std::sqrt(abp) * b / (1 - ab) * x0 + std::sqrt(1 - b) * (1 - abp) / (1 - ab) * x;
  const double expected = mean + std::sqrt(b * (1 - abp) / (1 - ab)) * z;
  float xs[1] = {x};
  const float es[1] = {e}, zs[1] = {z};
  s.Apply({t, t - 1, SamplerStepKind::kDdpm}, es, xs, zs);
  EXPECT_NEAR(xs[0], expected, 1e-6);
}

TEST(NoiseScheduleTest, LastDdpmStepReturnsClippedCleanSampleWithoutNoise) {
  const NoiseSchedule s(100);
  float x[2] = {0.5f, 3.0f};
  const float e[2] = {0.0f, 0.0f}, z[2] = {100.0f, 100.0f};
  s.Apply({0, -1, SamplerStepKind::kDdpm}, e, x, z);
  // At t = 0, x_{-1} = x0_hat: (x / sqrt(abar_0)) clipped, no noise.
  EXPECT_NEAR(x[0], 0.5 / std::sqrt(s.alpha_bar(0)), 1e-6);
  EXPECT_NEAR(x[1], 1.0, 1e-6);
}

TEST(NoiseScheduleTest, DdimStepByHandAndDeterministicAtEtaZero) {
  const NoiseSchedule s(100);
  const float x = -0.2f, e = 0.4f;
  const double ab = s.alpha_bar(90), abs = s.alpha_bar(80);
  const double x0 = (x - std::sqrt(1 - ab) * e) / std::sqrt(ab);
  const double expected = std::sqrt(abs) * std::clamp(x0, -1.0, 1.0) + std::sqrt(1 - abs) * e;
  float a[1] = {x}, b[1] = {x};
  const float es[1] = {e}, z1[1] = {5.0f}, z2[1] = {-5.0f};
  s.Apply({90, 80, SamplerStepKind::kDdim}, es, a, z1);
  s.Apply({90, 80, SamplerStepKind::kDdim}, es, b, z2);
  EXPECT_NEAR(a[0], expected, 1e-6);
  EXPECT_EQ(a[0], b[0]);  // eta = 0: the normals are never read
  float c[1] = {x};
  s.Apply({90, 80, SamplerStepKind::kDdim}, es, c, z1, 1.0);
  EXPECT_NE(c[0], a[0]);  // eta = 1 is stochastic
}

TEST(NoiseScheduleTest, AddNoiseThenOneDdimJumpToCleanRecoversX0) {
  // With the true noise, x0_hat is exact; a DDIM jump to s = -1 returns it.
  const NoiseSchedule s(100);
  const float x0[3] = {0.1f, -0.5f, 0.9f}, eps[3] = {1.0f, -2.0f, 0.5f}, z[3] = {};
  float x[3];
  s.AddNoise(30, x0, eps, x);
  s.Apply({30, -1, SamplerStepKind::kDdim}, eps, x, z);
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(x[i], x0[i], 1e-5);
}

TEST(NoiseScheduleTest, Plans) {
  const NoiseSchedule s(100);
  const auto ddpm = DdpmPlan(s);
  ASSERT_EQ(ddpm.size(), 100u);
  EXPECT_EQ(ddpm.front().t, 99);
  EXPECT_EQ(ddpm.back().t, 0);
  const auto ddim = DdimPlan(s, 10);
  ASSERT_EQ(ddim.size(), 10u);
  EXPECT_EQ(ddim.front().t, 90);
  EXPECT_EQ(ddim.front().s, 80);
  EXPECT_EQ(ddim.back().t, 0);
  EXPECT_EQ(ddim.back().s, -1);
  // Where K does not divide 100 the plan still starts near the top and keeps to it:
  // 51 steps once started at t = 50 (the ratio 100 / 51 rounded down to 1).
  for (const int k : {3, 7, 33, 34, 51, 99, 100}) {
    const auto plan = DdimPlan(s, k);
    ASSERT_EQ(plan.size(), static_cast<size_t>(k));
    EXPECT_GE(plan.front().t, 100 - (100 + k - 1) / k) << k;
    EXPECT_EQ(plan.back().t, 0) << k;
    EXPECT_EQ(plan.back().s, -1) << k;
    for (size_t j = 0; j + 1 < plan.size(); ++j) {
      EXPECT_EQ(plan[j].s, plan[j + 1].t) << k;
      EXPECT_GT(plan[j].t, plan[j].s) << k;
    }
  }
  EXPECT_EQ(DdimPlan(s, 51).front().t, 98);  // floor(50 * 100 / 51)
  const auto hybrid = HybridPlan(s, 10, 10);
  ASSERT_EQ(hybrid.size(), 20u);
  EXPECT_EQ(hybrid[0].t, 99);
  EXPECT_EQ(hybrid[0].s, 90);
  EXPECT_EQ(hybrid[9].t, 18);
  EXPECT_EQ(hybrid[9].s, 9);
  EXPECT_EQ(hybrid[9].kind, SamplerStepKind::kDdim);
  EXPECT_EQ(hybrid[10].t, 9);
  EXPECT_EQ(hybrid[10].kind, SamplerStepKind::kDdpm);
  EXPECT_EQ(hybrid[19].t, 0);
  for (size_t j = 0; j + 1 < hybrid.size(); ++j) EXPECT_EQ(hybrid[j].s, hybrid[j + 1].t);
  EXPECT_EQ(PlanFromName(s, "hybrid").size(), 20u);
  EXPECT_EQ(PlanFromName(s, "ddim-10").size(), 10u);
  EXPECT_EQ(PlanFromName(s, "hybrid-5-3").size(), 8u);
  EXPECT_EQ(PlanFromName(s, "ddpm").size(), 100u);
}

TEST(NoiseScheduleTest, BadSamplerNamesAreRefused) {
  const NoiseSchedule s(100);
  for (const char* name : {"ddim", "ddim-", "ddim-x", "hybrid-3", "fast", "ddim-0", "ddim-1"}) {
    try {
      PlanFromName(s, name);
      FAIL() << name;
    } catch (const std::invalid_argument& e) {
      EXPECT_THAT(e.what(), ::testing::AnyOf(HasSubstr(name), HasSubstr("steps"))) << name;
    }
  }
}

}  // namespace
}  // namespace glimpse
