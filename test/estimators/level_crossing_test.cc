// Tests for estimators/level_crossing.h: crossings of hand-made functions, from either
// side, through -inf, and the evaluations TOMS 748 saves over bisection.
#include "estimators/level_crossing.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

namespace glimpse {
namespace {

constexpr double kResolution = 1e-9;
// Bisection from a bracket of 3 to 1e-9 takes 32 steps; TOMS 748 needs far fewer on a
// smooth function.
constexpr int kMaxSmoothEvaluations = 12;

double Parabola(double x) { return -x * x; }

TEST(LevelCrossingTest, FindsTheCrossingOfAParabolaFromBelowAndAbove) {
  int evaluations = 0;
  // f = -x^2 falls to -1 at x = +1 and x = -1.
  const double up = LevelCrossing(Parabola, -1.0, 0.0, 0.0, 3.0, -9.0, kResolution, &evaluations);
  EXPECT_LE(up, 1.0);
  EXPECT_GE(up, 1.0 - 2.0 * kResolution);
  EXPECT_GE(Parabola(up), -1.0);
  EXPECT_LE(evaluations, kMaxSmoothEvaluations);
  evaluations = 0;
  const double down =
      LevelCrossing(Parabola, -1.0, 0.0, 0.0, -3.0, -9.0, kResolution, &evaluations);
  EXPECT_GE(down, -1.0);
  EXPECT_LE(down, -1.0 + 2.0 * kResolution);
  EXPECT_LE(evaluations, kMaxSmoothEvaluations);
}

TEST(LevelCrossingTest, BisectsPastInfiniteValues) {
  // An impossible region beyond x = 2: the log-likelihood is -inf there.
  auto f = [](double x) {
    return x < 2.0 ? -x * x : -std::numeric_limits<double>::infinity();
  };
  const double x = LevelCrossing(f, -1.0, 0.0, 0.0, 3.0, f(3.0), kResolution);
  EXPECT_NEAR(x, 1.0, 2.0 * kResolution);
  EXPECT_GE(f(x), -1.0);
}

TEST(LevelCrossingTest, ReturnsTheInsideEndOfANarrowBracket) {
  int evaluations = 0;
  EXPECT_EQ(LevelCrossing(Parabola, -1.0, 0.5, -0.25, 0.5 + 1e-12, -0.26, kResolution,
                          &evaluations),
            0.5);
  EXPECT_EQ(evaluations, 0);
}

}  // namespace
}  // namespace glimpse
