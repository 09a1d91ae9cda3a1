// Tests for models/geometry.h: WrapAngle's range (-pi, pi] and LocalFrame's axes.
#include "models/geometry.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace glimpse {
namespace {

// Round-off allowed when comparing a wrapped angle with a hand-computed value.
constexpr double kAngleTolerance = 1e-12;

TEST(WrapAngleTest, PiStaysPi) { EXPECT_EQ(WrapAngle(kPi), kPi); }

TEST(WrapAngleTest, MinusPiBecomesPi) { EXPECT_EQ(WrapAngle(-kPi), kPi); }

TEST(WrapAngleTest, ThreePiBecomesPi) { EXPECT_NEAR(WrapAngle(3.0 * kPi), kPi, kAngleTolerance); }

TEST(WrapAngleTest, HandCases) {
  EXPECT_EQ(WrapAngle(0.0), 0.0);
  EXPECT_NEAR(WrapAngle(7.0), 7.0 - 2.0 * kPi, kAngleTolerance);
  EXPECT_NEAR(WrapAngle(-7.0), -7.0 + 2.0 * kPi, kAngleTolerance);
  EXPECT_NEAR(WrapAngle(0.5), 0.5, kAngleTolerance);
  EXPECT_NEAR(WrapAngle(-0.5), -0.5, kAngleTolerance);
  // Just below pi stays put; just above pi goes to just above -pi.
  EXPECT_NEAR(WrapAngle(kPi - 1e-3), kPi - 1e-3, kAngleTolerance);
  EXPECT_NEAR(WrapAngle(kPi + 1e-3), -kPi + 1e-3, kAngleTolerance);
  // The example of the header comment: heading 3.1, bearing -3.1.
  EXPECT_NEAR(WrapAngle(-3.1 - 3.1), 2.0 * kPi - 6.2, kAngleTolerance);
}

TEST(WrapAngleTest, RandomAnglesLandInRangeAndDifferByMultipleOfTwoPi) {
  std::mt19937_64 rng(12345);
  std::uniform_real_distribution<double> angle(-100.0, 100.0);
  for (int i = 0; i < 100000; ++i) {
    const double a = angle(rng);
    const double w = WrapAngle(a);
    ASSERT_GT(w, -kPi) << "angle " << a;
    ASSERT_LE(w, kPi) << "angle " << a;
    const double turns = (a - w) / (2.0 * kPi);
    // |a| <= 100 so the round-off of a - w is a few ulps of 100.
    ASSERT_NEAR(turns, std::round(turns), 1e-12) << "angle " << a;
  }
}

TEST(WrapAngleTest, NearMultiplesOfPiStayInRange) {
  // Odd multiples of pi and their neighbouring doubles are where the boundary is decided.
  for (int k = -51; k <= 51; k += 2) {
    double a = k * kPi;
    for (int step = 0; step < 4; ++step) a = std::nextafter(a, -1e9);
    for (int step = 0; step < 8; ++step, a = std::nextafter(a, 1e9)) {
      const double w = WrapAngle(a);
      ASSERT_GT(w, -kPi) << "angle " << a;
      ASSERT_LE(w, kPi) << "angle " << a;
    }
  }
}

TEST(LocalFrameTest, PointAheadOfAgentHeadingNorthIsOnPlusX) {
  const LocalFrame frame(Vec2(3.0, 4.0), kPi / 2);
  const Vec2 ahead = frame(Vec2(3.0, 9.0));  // 5 units north
  EXPECT_NEAR(ahead.x(), 5.0, kAngleTolerance);
  EXPECT_NEAR(ahead.y(), 0.0, kAngleTolerance);
  const Vec2 left = frame(Vec2(1.0, 4.0));  // 2 units west = the agent's left
  EXPECT_NEAR(left.x(), 0.0, kAngleTolerance);
  EXPECT_NEAR(left.y(), 2.0, kAngleTolerance);
}

TEST(LocalFrameTest, PreservesDistances) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-50.0, 50.0);
  for (int i = 0; i < 1000; ++i) {
    const Vec2 origin(u(rng), u(rng)), p(u(rng), u(rng));
    const LocalFrame frame(origin, u(rng));
    EXPECT_NEAR(frame(p).norm(), (p - origin).norm(), 1e-10);
  }
}

}  // namespace
}  // namespace glimpse
