// Tests for inference/frechet_distance.h: the row-by-row dynamic programme against the
// textbook memoised recursion of Eiter and Mannila, and hand cases.
#include "inference/frechet_distance.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

namespace glimpse {
namespace {

using ::testing::HasSubstr;

constexpr double kDistanceTolerance = 1e-12;

// c(i, j) = max(d(a_i, b_j), min(c(i-1, j), c(i-1, j-1), c(i, j-1))), memoised.
class ReferenceFrechet {
 public:
  ReferenceFrechet(const std::vector<Vec2>& a, const std::vector<Vec2>& b)
      : a_(a), b_(b), memo_(a.size() * b.size(), -1.0) {}
  double operator()() { return Coupling(a_.size() - 1, b_.size() - 1); }

 private:
  double Coupling(size_t i, size_t j) {
    double& m = memo_[i * b_.size() + j];
    if (m >= 0.0) return m;
    const double d = (a_[i] - b_[j]).norm();
    if (i == 0 && j == 0) return m = d;
    if (i == 0) return m = std::max(Coupling(0, j - 1), d);
    if (j == 0) return m = std::max(Coupling(i - 1, 0), d);
    return m = std::max(
               std::min({Coupling(i - 1, j), Coupling(i - 1, j - 1), Coupling(i, j - 1)}), d);
  }
  const std::vector<Vec2>& a_;
  const std::vector<Vec2>& b_;
  std::vector<double> memo_;
};

std::vector<Vec2> RandomCurve(std::mt19937_64& rng, size_t n) {
  std::uniform_real_distribution<double> u(-10.0, 10.0);
  std::vector<Vec2> curve;
  for (size_t i = 0; i < n; ++i) curve.emplace_back(u(rng), u(rng));
  return curve;
}

TEST(DiscreteFrechetTest, MatchesMemoisedRecursionOnRandomCurves) {
  std::mt19937_64 rng(8);
  std::uniform_int_distribution<size_t> length(1, 12);
  for (int trial = 0; trial < 500; ++trial) {
    const auto a = RandomCurve(rng, length(rng)), b = RandomCurve(rng, length(rng));
    const double reference = ReferenceFrechet(a, b)();
    EXPECT_NEAR(DiscreteFrechet(a, b), reference, kDistanceTolerance)
        << "lengths " << a.size() << " and " << b.size();
    // Symmetric.
    EXPECT_NEAR(DiscreteFrechet(b, a), reference, kDistanceTolerance);
  }
}

TEST(DiscreteFrechetTest, ACurveWithANonFinitePointIsRefused) {
  // The max and min of the recursion drop NaN: a NaN curve would be at distance 0.
  const std::vector<Vec2> good = {Vec2(0, 0), Vec2(1, 0)};
  const std::vector<Vec2> bad = {Vec2(0, 0), Vec2(std::nan(""), 0)};
  const std::vector<Vec2> far = {Vec2(0, 0), Vec2(INFINITY, 0)};
  EXPECT_THROW(DiscreteFrechet(good, bad), std::invalid_argument);
  EXPECT_THROW(DiscreteFrechet(bad, good), std::invalid_argument);
  EXPECT_THROW(DiscreteFrechet(far, good), std::invalid_argument);
}

TEST(DiscreteFrechetTest, IdenticalCurvesAreAtDistanceZero) {
  std::mt19937_64 rng(9);
  const auto a = RandomCurve(rng, 50);
  EXPECT_EQ(DiscreteFrechet(a, a), 0.0);
}

TEST(DiscreteFrechetTest, ParallelSegments) {
  // Two horizontal segments 3 apart, sampled at the same x: every coupled pair is 3 apart.
  std::vector<Vec2> a, b;
  for (int i = 0; i <= 10; ++i) {
    a.emplace_back(i, 0.0);
    b.emplace_back(i, 3.0);
  }
  EXPECT_NEAR(DiscreteFrechet(a, b), 3.0, kDistanceTolerance);
  // Shifted along by one sample: the ends force a coupling of (0,0) with (1,3).
  std::vector<Vec2> shifted;
  for (int i = 1; i <= 11; ++i) shifted.emplace_back(i, 3.0);
  EXPECT_NEAR(DiscreteFrechet(a, shifted), std::sqrt(10.0), kDistanceTolerance);
}

TEST(DiscreteFrechetTest, SinglePointIsTheFarthestPointOfTheOtherCurve) {
  const std::vector<Vec2> point = {Vec2(0, 0)};
  const std::vector<Vec2> curve = {Vec2(1, 0), Vec2(0, 5), Vec2(-2, 0)};
  EXPECT_NEAR(DiscreteFrechet(point, curve), 5.0, kDistanceTolerance);
}

TEST(DiscreteFrechetTest, EmptyCurveThrows) {
  const std::vector<Vec2> empty, one = {Vec2(0, 0)};
  try {
    DiscreteFrechet(empty, one);
    FAIL() << "empty first curve accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_THAT(std::string(e.what()), HasSubstr("empty"));
  }
  EXPECT_THROW(DiscreteFrechet(one, empty), std::invalid_argument);
}

TEST(NormalizedFrechetTest, IsAPercentageOfTheStartGoalDistance) {
  const std::vector<Vec2> a = {Vec2(0, 0), Vec2(10, 0)}, b = {Vec2(0, 3), Vec2(10, 3)};
  EXPECT_NEAR(NormalizedFrechet(a, b, Vec2(0, 0), Vec2(30, 40)), 100.0 * 3.0 / 50.0,
              kDistanceTolerance);
  EXPECT_THROW(NormalizedFrechet(a, b, Vec2(1, 1), Vec2(1, 1)), std::invalid_argument);
}

}  // namespace
}  // namespace glimpse
