// Tests for models/action_noise.h: the density against hand-computed values and
// numerical integration, and the sampler against its own moments.
#include "models/action_noise.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "inference/random_stream.h"

namespace glimpse {
namespace {

using ::testing::HasSubstr;

constexpr double kLogDensityTolerance = 1e-12;
// Riemann sum of a smooth density on a fine grid.
constexpr double kIntegralTolerance = 1e-6;
// Sample moments over kSamples draws: the standard error of the mean is sigma/sqrt(N)
// and of the standard deviation about sigma/sqrt(2N); 5 standard errors.
constexpr int kSamples = 200000;
constexpr double kMomentStandardErrors = 5.0;

double LogNormal(double x, double mean, double sigma) {
  const double z = (x - mean) / sigma;
  return -0.5 * z * z - std::log(sigma * std::sqrt(2.0 * kPi));
}

TEST(ActionNoiseTest, LogDensityIsTheProductOfGaussians) {
  ActionNoise noise;
  noise.sigma = {0.02, 0.003, 0.0};
  const Action mean(0.4, 0.01, 0.0), u(0.43, 0.008, 123.0);  // entry 2 is ignored (dim 2)
  EXPECT_NEAR(noise.LogDensity(u, mean, 2),
              LogNormal(0.43, 0.4, 0.02) + LogNormal(0.008, 0.01, 0.003), kLogDensityTolerance);
  // Hand value: z = (1.5, -0.6667); -0.5 (2.25 + 0.4444) - log(0.02 * 0.003 * 2 pi).
  const double hand = -0.5 * (2.25 + 4.0 / 9.0) - std::log(0.02 * 0.003 * 2.0 * kPi);
  EXPECT_NEAR(noise.LogDensity(u, mean, 2), hand, kLogDensityTolerance);
}

TEST(ActionNoiseTest, LogDensityWithLapseMixesInTheUniform) {
  ActionNoise noise;
  noise.sigma = {0.02, 0.003, 0.0};
  noise.lapse = 0.1;
  noise.lapse_lower = {-1.0, -0.1, -1.0};
  noise.lapse_upper = {1.0, 0.1, 1.0};
  const double area = 2.0 * 0.2;
  const Action mean(0.4, 0.01, 0.0);
  for (const Action& u : {Action(0.43, 0.008, 0.0), Action(0.9, -0.05, 0.0), Action(0.4, 0.01, 0.0)}) {
    const double gauss = std::exp(LogNormal(u[0], mean[0], 0.02) + LogNormal(u[1], mean[1], 0.003));
    EXPECT_NEAR(noise.LogDensity(u, mean, 2), std::log(0.9 * gauss + 0.1 / area),
                kLogDensityTolerance)
        << u.transpose();
  }
  // Far in the tail the Gaussian underflows; the lapse term bounds the cost.
  const Action far(-0.9, 0.09, 0.0);
  EXPECT_NEAR(noise.LogDensity(far, mean, 2),
              std::log(0.1 / area) +
                  std::log1p(0.9 * std::exp(LogNormal(-0.9, 0.4, 0.02) + LogNormal(0.09, 0.01, 0.003) -
                                            std::log(0.1 / area))),
              kLogDensityTolerance);
  EXPECT_TRUE(std::isfinite(noise.LogDensity(far, mean, 2)));
  // Outside the lapse box only the Gaussian part remains.
  const Action outside(1.5, 0.01, 0.0);
  EXPECT_NEAR(noise.LogDensity(outside, mean, 2),
              std::log(0.9) + LogNormal(1.5, 0.4, 0.02) + LogNormal(0.01, 0.01, 0.003),
              kLogDensityTolerance);
}

double IntegrateOneDimensional(const ActionNoise& noise, double mean, double lo, double hi, int n) {
  const double dx = (hi - lo) / n;
  double sum = 0.0;
  for (int i = 0; i < n; ++i) {
    const double x = lo + (i + 0.5) * dx;
    sum += std::exp(noise.LogDensity(Action(x, 0, 0), Action(mean, 0, 0), 1)) * dx;
  }
  return sum;
}

TEST(ActionNoiseTest, DensityIntegratesToOne) {
  ActionNoise noise;
  noise.sigma = {0.05, 0.0, 0.0};
  EXPECT_NEAR(IntegrateOneDimensional(noise, 0.2, -1.0, 1.5, 200000), 1.0, kIntegralTolerance);
  noise.lapse = 0.25;
  noise.lapse_lower = {-0.5, 0, 0};
  noise.lapse_upper = {1.0, 0, 0};
  // The uniform's jumps at +-0.5 / 1.0 fall on cell edges of this grid.
  EXPECT_NEAR(IntegrateOneDimensional(noise, 0.2, -1.0, 1.5, 200000), 1.0, kIntegralTolerance);
}

TEST(ActionNoiseTest, ValidForScoringNeedsPositiveSigmaOnEveryUsedEntry) {
  ActionNoise noise;
  noise.sigma = {0.01, 0.0, 0.0};
  std::string why;
  EXPECT_TRUE(noise.IsValidForScoring(1, &why));
  EXPECT_FALSE(noise.IsValidForScoring(2, &why));
  EXPECT_THAT(why, HasSubstr("sigma[1]"));
  noise.sigma = {0.01, 0.001, 0.0};
  noise.lapse = 1.0;
  EXPECT_FALSE(noise.IsValidForScoring(2, &why));
  EXPECT_THAT(why, HasSubstr("lapse"));
  noise.lapse = 0.1;
  noise.lapse_upper[0] = noise.lapse_lower[0];
  EXPECT_FALSE(noise.IsValidForScoring(2, &why));
  EXPECT_THAT(why, HasSubstr("lapse box"));
}

TEST(ActionNoiseTest, DefaultScoringNoiseIsValidAndNoiseFreeIsNot) {
  EXPECT_TRUE(DefaultScoringNoise().IsValidForScoring(2, nullptr));
  EXPECT_EQ(DefaultScoringNoise().sigma[0], 1e-3);
  EXPECT_EQ(DefaultScoringNoise().sigma[1], 1e-4);
  EXPECT_EQ(DefaultScoringNoise().lapse, 0.0);
  EXPECT_TRUE(ActionNoise().IsNoiseFree());
  EXPECT_FALSE(ActionNoise().IsValidForScoring(2, nullptr));
}

TEST(ActionNoiseTest, SampleWithFixedUniformsIsReproducibleAndHandComputed) {
  ActionNoise noise;
  noise.sigma = {0.02, 0.003, 0.0};
  const std::vector<double> uniforms = {0.9, 0.3, 0.25, 0.125, 0.5, 0.75, 0.6, 0.7};
  const Action mean(0.4, 0.01, 0.0);
  const Action a = noise.Sample(mean, 2, uniforms), b = noise.Sample(mean, 2, uniforms);
  EXPECT_EQ(a, b);
  // Box-Muller on (0.25, 0.125) and (0.5, 0.75).
  EXPECT_NEAR(a[0], 0.4 + 0.02 * std::sqrt(-2 * std::log(0.25)) * std::cos(2 * kPi * 0.125), 1e-15);
  EXPECT_NEAR(a[1], 0.01 + 0.003 * std::sqrt(-2 * std::log(0.5)) * std::cos(2 * kPi * 0.75), 1e-15);
  EXPECT_EQ(a[2], 0.0);
  // A lapse draw (uniforms[0] < lapse) is uniform on the lapse box.
  noise.lapse = 0.95;
  const Action lapsed = noise.Sample(mean, 2, uniforms);
  EXPECT_NEAR(lapsed[0], -1.0 + 2.0 * 0.3, 1e-15);
  EXPECT_NEAR(lapsed[1], -0.1 + 0.2 * 0.25, 1e-15);
}

TEST(ActionNoiseTest, SampleMomentsMatchSigma) {
  ActionNoise noise;
  noise.sigma = {0.02, 0.003, 0.0};
  const Action mean(0.4, 0.01, 0.0);
  const RandomStream stream(77, RandomStream::Purpose::kActionNoise);
  double sum[2] = {0, 0}, sum2[2] = {0, 0};
  for (int i = 0; i < kSamples; ++i) {
    const auto a = stream.Uniforms(0, static_cast<uint32_t>(i), 0);
    const auto b = stream.Uniforms(0, static_cast<uint32_t>(i), 1);
    const double uniforms[ActionNoise::kUniformsPerSample] = {a[0], a[1], a[2], a[3],
                                                              b[0], b[1], b[2], b[3]};
    const Action u = noise.Sample(mean, 2, uniforms);
    for (int k = 0; k < 2; ++k) {
      sum[k] += u[k] - mean[k];
      sum2[k] += (u[k] - mean[k]) * (u[k] - mean[k]);
    }
  }
  for (int k = 0; k < 2; ++k) {
    const double m = sum[k] / kSamples;
    const double sd = std::sqrt(sum2[k] / kSamples - m * m);
    const double sigma = noise.sigma[k];
    EXPECT_NEAR(m, 0.0, kMomentStandardErrors * sigma / std::sqrt(kSamples)) << "entry " << k;
    EXPECT_NEAR(sd, sigma, kMomentStandardErrors * sigma / std::sqrt(2.0 * kSamples)) << "entry " << k;
  }
}

}  // namespace
}  // namespace glimpse
