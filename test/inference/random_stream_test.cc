// Tests for inference/random_stream.h: addressed draws are pure functions of their
// address, distinct addresses give distinct draws, and the draws look uniform.
#include "inference/random_stream.h"

#include <gtest/gtest.h>

#include <cmath>
#include <set>

namespace glimpse {
namespace {

constexpr int kDraws = 200000;
// Mean of N uniforms has standard deviation 1/sqrt(12 N); 5 of them.
constexpr double kMeanTolerance = 5.0 / std::sqrt(12.0 * kDraws);

TEST(RandomStreamTest, SameAddressGivesTheSameValue) {
  const RandomStream a(42, RandomStream::Purpose::kDetection);
  const RandomStream b(42, RandomStream::Purpose::kDetection);
  EXPECT_EQ(a.Uniform(3, 100, 7), b.Uniform(3, 100, 7));
  EXPECT_EQ(a.Uniforms(3, 100, 7), a.Uniforms(3, 100, 7));
  // Uniform is the first of the four.
  EXPECT_EQ(a.Uniform(3, 100, 7), a.Uniforms(3, 100, 7)[0]);
}

TEST(RandomStreamTest, DifferentAddressGivesDifferentValues) {
  const RandomStream base(42, RandomStream::Purpose::kDetection);
  const double u = base.Uniform(3, 100, 7);
  EXPECT_NE(u, RandomStream(42, RandomStream::Purpose::kMarginal).Uniform(3, 100, 7));
  EXPECT_NE(u, RandomStream(43, RandomStream::Purpose::kDetection).Uniform(3, 100, 7));
  // The high half of the 64-bit seed matters too.
  EXPECT_NE(u, RandomStream(42 + (uint64_t{1} << 32), RandomStream::Purpose::kDetection)
                   .Uniform(3, 100, 7));
  EXPECT_NE(u, base.Uniform(4, 100, 7));
  EXPECT_NE(u, base.Uniform(3, 101, 7));
  EXPECT_NE(u, base.Uniform(3, 100, 8));
}

TEST(RandomStreamTest, NeighbouringAddressesNeverCollide) {
  const RandomStream stream(1, RandomStream::Purpose::kLayout);
  std::set<double> seen;
  for (uint32_t t = 0; t < 20; ++t)
    for (uint32_t s = 0; s < 20; ++s)
      for (uint32_t i = 0; i < 20; ++i)
        for (double u : stream.Uniforms(t, s, i)) seen.insert(u);
  // 32 000 values from 2^32 possibilities: a collision has probability ~ 0.1, so allow a
  // couple, but a counter that ignored a coordinate would collide thousands of times.
  EXPECT_GE(seen.size(), 20u * 20u * 20u * 4u - 3u);
}

TEST(RandomStreamTest, UniformsLieStrictlyInsideTheUnitInterval) {
  const RandomStream stream(7, RandomStream::Purpose::kActionNoise);
  for (int i = 0; i < kDraws / 4; ++i)
    for (double u : stream.Uniforms(0, static_cast<uint32_t>(i), 0)) {
      ASSERT_GT(u, 0.0);
      ASSERT_LT(u, 1.0);
    }
}

TEST(RandomStreamTest, MeanAndSpreadAreThoseOfAUniform) {
  const RandomStream stream(9, RandomStream::Purpose::kEstimator);
  double sum = 0.0, sum2 = 0.0;
  int below_tenth = 0;
  for (int i = 0; i < kDraws; ++i) {
    const double u = stream.Uniform(static_cast<uint32_t>(i % 97), static_cast<uint32_t>(i), 5);
    sum += u;
    sum2 += u * u;
    below_tenth += u < 0.1;
  }
  EXPECT_NEAR(sum / kDraws, 0.5, kMeanTolerance);
  // Variance of U(0,1) is 1/12; its estimator's sd is about sqrt(1/180 / N).
  EXPECT_NEAR(sum2 / kDraws - (sum / kDraws) * (sum / kDraws), 1.0 / 12.0,
              5.0 * std::sqrt(1.0 / 180.0 / kDraws));
  // Binomial(N, 0.1): sd sqrt(N 0.09).
  EXPECT_NEAR(below_tenth, 0.1 * kDraws, 5.0 * std::sqrt(0.09 * kDraws));
}

}  // namespace
}  // namespace glimpse
