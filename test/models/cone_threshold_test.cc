// Tests for the exact-profile and smoothing hooks of models/cone_observation_space.h:
// MembershipThreshold against the exact test ConeContainsDisc (and the engine's batch
// path through Bind), its monotonicity, SmoothConeMembership's limit as the
// temperature goes to 0, and SmoothWeight's gradient against finite differences.
#include "models/cone_observation_space.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <optional>
#include <random>
#include <vector>

#include "models/geometry.h"

namespace glimpse {
namespace {

constexpr int kTrials = 20000;
// The threshold is probed this far on either side: tau (1 +- kProbeRelative) +- kProbeAbsolute.
constexpr double kProbeRelative = 1e-9;
constexpr double kProbeAbsolute = 1e-9;
// Relative rounding of a float (SensedObstacle stores floats).
constexpr double kFloatRelative = 1e-6;
// "Away from the boundary": both product thresholds of the smooth form (entry range
// d - R and tangent half-angle) are at least this far from the parameter.
constexpr double kRangeMargin = 5.0;
constexpr double kAngleMargin = 0.05;
// At the smallest temperature the smooth membership equals the hard one to this.
constexpr double kSmoothLimitTolerance = 1e-9;
// Central differences: steps per parameter and the accepted error.
constexpr double kRangeStep = 1e-5;
constexpr double kAngleStep = 1e-7;
constexpr double kGradientAbsoluteTolerance = 1e-5;
constexpr double kGradientRelativeTolerance = 1e-5;

constexpr double kInf = std::numeric_limits<double>::infinity();

struct Case {
  SensedObstacle obstacle;
  double r, theta;
};

// Obstacles around the sensor, on every side, some covering the apex; cones from
// narrow to a half-plane and beyond.
class CaseGenerator {
 public:
  explicit CaseGenerator(uint64_t seed) : rng_(seed) {}
  Case Next() {
    std::uniform_real_distribution<double> pos(-160.0, 160.0), radius(0.5, 25.0),
        range(5.0, 130.0), angle(0.05, kPi);
    Case c;
    c.obstacle = MakeSensedObstacle(pos(rng_), pos(rng_), radius(rng_));
    c.r = range(rng_);
    c.theta = angle(rng_);
    return c;
  }

 private:
  std::mt19937_64 rng_;
};

bool Exact(const SensedObstacle& o, double r, double theta) {
  return ConeContainsDisc(o, r, std::cos(theta), std::sin(theta));
}

// The engine's path: Bind + the branchless batch Weights.
bool Batch(const ConeObservationSpace& cone, const SensedObstacle& o, double r, double theta) {
  const auto m = cone.Bind(std::vector<double>{r, theta});
  double w = -1.0;
  m->Weights(std::span<const SensedObstacle>(&o, 1), std::span<double>(&w, 1));
  EXPECT_TRUE(w == 0.0 || w == 1.0) << w;
  return w == 1.0;
}

double Above(double tau, double absolute) { return tau * (1.0 + kProbeRelative) + absolute; }
double Below(double tau, double absolute) { return tau * (1.0 - kProbeRelative) - absolute; }

// Membership as a function of parameter `index` with the other at the case's value.
bool ExactAt(const Case& c, int index, double value) {
  return index == 0 ? Exact(c.obstacle, value, c.theta) : Exact(c.obstacle, c.r, value);
}
bool BatchAt(const ConeObservationSpace& cone, const Case& c, int index, double value) {
  return index == 0 ? Batch(cone, c.obstacle, value, c.theta)
                    : Batch(cone, c.obstacle, c.r, value);
}

void ExpectThresholdAgreesWithExactTest(int index, double probe_absolute) {
  const ConeObservationSpace cone;
  CaseGenerator gen(index == 0 ? 11 : 12);
  int finite = 0, always = 0, never = 0;
  // The largest value each parameter can take (r_obs: any finite range; theta_obs: pi).
  const double largest = index == 0 ? 1e9 : kPi;
  const double smallest = index == 0 ? 1e-9 : 1e-9;
  for (int trial = 0; trial < kTrials; ++trial) {
    const Case c = gen.Next();
    const std::vector<double> params = {c.r, c.theta};
    const std::optional<double> tau = cone.MembershipThreshold(c.obstacle, index, params);
    ASSERT_TRUE(tau.has_value());
    ASSERT_FALSE(std::isnan(*tau));
    const auto where = [&] {
      return ::testing::Message() << "obstacle (" << c.obstacle.x << ", " << c.obstacle.y
                                  << ") R " << c.obstacle.radius << ", r " << c.r << ", theta "
                                  << c.theta << ", threshold " << *tau;
    };
    if (*tau == -kInf) {  // always inside
      ++always;
      EXPECT_TRUE(ExactAt(c, index, smallest)) << where();
      EXPECT_TRUE(ExactAt(c, index, largest)) << where();
      EXPECT_TRUE(BatchAt(cone, c, index, smallest)) << where();
      continue;
    }
    if (*tau == kInf) {  // never inside
      ++never;
      EXPECT_FALSE(ExactAt(c, index, largest)) << where();
      EXPECT_FALSE(ExactAt(c, index, index == 0 ? 1e3 : 0.5 * kPi)) << where();
      EXPECT_FALSE(BatchAt(cone, c, index, index == 0 ? 1e6 : kPi)) << where();
      continue;
    }
    ++finite;
    EXPECT_GE(*tau, 0.0) << where();
    if (index == 1) {
      EXPECT_LE(*tau, kPi) << where();
    }
    const double above = Above(*tau, probe_absolute), below = Below(*tau, probe_absolute);
    if (index == 0 || above <= kPi) {
      EXPECT_TRUE(ExactAt(c, index, above)) << where();
      EXPECT_TRUE(BatchAt(cone, c, index, above)) << where();
    }
    if (below > 0.0) {
      EXPECT_FALSE(ExactAt(c, index, below)) << where();
      EXPECT_FALSE(BatchAt(cone, c, index, below)) << where();
    }
  }
  // Every kind of case was exercised.
  EXPECT_GT(finite, kTrials / 10);
  EXPECT_GT(never, kTrials / 10);
  EXPECT_GT(always, 10);
}

TEST(ConeThresholdTest, RangeThresholdAgreesWithTheExactTest) {
  ExpectThresholdAgreesWithExactTest(0, kProbeAbsolute);
}

// The angle threshold must come from the centre (x, y) itself, as the exact test's
// edge and tip branches do: taken from the float-rounded SensedObstacle::distance it
// was off by up to ~2e-6 rad and failed here on about 60% of the finite cases.
TEST(ConeThresholdTest, AngleThresholdAgreesWithTheExactTest) {
  ExpectThresholdAgreesWithExactTest(1, kProbeAbsolute);
}

TEST(ConeThresholdTest, MembershipIsMonotoneInEachParameter) {
  CaseGenerator gen(13);
  constexpr int kGrid = 200;
  for (int trial = 0; trial < kTrials / 10; ++trial) {
    const Case c = gen.Next();
    for (int index = 0; index < 2; ++index) {
      bool was_inside = false;
      for (int k = 1; k <= kGrid; ++k) {
        const double value = index == 0 ? 150.0 * k / kGrid : kPi * k / kGrid;
        const bool inside = ExactAt(c, index, value);
        EXPECT_TRUE(inside || !was_inside)
            << "membership fell at " << (index == 0 ? "r_obs = " : "theta_obs = ") << value;
        was_inside = inside;
      }
    }
  }
}

TEST(ConeThresholdTest, ThresholdIsMonotoneInTheOtherParameter) {
  // A wider cone is entered at a smaller range, and a longer one at a smaller angle.
  const ConeObservationSpace cone;
  CaseGenerator gen(14);
  for (int trial = 0; trial < kTrials / 10; ++trial) {
    const Case c = gen.Next();
    if (c.obstacle.distance <= c.obstacle.radius) continue;  // -inf for every value
    double last0 = kInf, last1 = kInf;
    for (int k = 1; k <= 50; ++k) {
      const double theta = kPi * k / 50, r = 150.0 * k / 50;
      const double t0 = *cone.MembershipThreshold(c.obstacle, 0, std::vector<double>{c.r, theta});
      const double t1 = *cone.MembershipThreshold(c.obstacle, 1, std::vector<double>{r, c.theta});
      // r_obs: to the float rounding of the stored distance, which the wedge branch
      // uses and the edge branch does not.
      EXPECT_LE(t0, last0 + kFloatRelative * std::abs(last0)) << "theta " << theta;
      EXPECT_LE(t1, last1 + kProbeAbsolute) << "r " << r;
      last0 = t0, last1 = t1;
    }
  }
}

TEST(ConeThresholdTest, NoThresholdForOtherIndices) {
  const ConeObservationSpace cone;
  const SensedObstacle o = MakeSensedObstacle(30.0, 5.0, 10.0);
  EXPECT_FALSE(cone.MembershipThreshold(o, 2, std::vector<double>{40.0, 0.5}).has_value());
  EXPECT_FALSE(cone.MembershipThreshold(o, -1, std::vector<double>{40.0, 0.5}).has_value());
}

// ---------------------------------------------------------------------------------
// The smooth form.

struct ProductTest {
  double entry_range, entry_angle;
};

ProductTest Entry(const SensedObstacle& o) {
  const double d = o.distance, R = o.radius;
  return {d - R, std::atan2(std::abs(double{o.y}), double{o.x}) - std::asin(R / d)};
}

TEST(ConeSmoothTest, TendsToTheHardTestAwayFromTheBoundary) {
  CaseGenerator gen(15);
  const std::vector<double> temperatures = {0.05, 0.01, 0.002, 1e-4};
  int compared = 0, corner = 0;
  for (int trial = 0; trial < kTrials; ++trial) {
    const Case c = gen.Next();
    const SensedObstacle& o = c.obstacle;
    if (o.distance <= o.radius) {
      EXPECT_EQ(SmoothConeMembership(o, c.r, c.theta, 1.0, 0.01), 1.0);
      continue;
    }
    const ProductTest e = Entry(o);
    if (std::abs(c.r - e.entry_range) < kRangeMargin ||
        std::abs(c.theta - e.entry_angle) < kAngleMargin)
      continue;
    const bool hard = Exact(o, c.r, c.theta);
    const bool product = c.r > e.entry_range && c.theta > e.entry_angle;
    // The smooth form's region (in range along the bearing and within the tangent
    // half-angle) contains the exact one: every point of a disc in the sector is
    // within r_obs of the apex and at an angle of at least the tangent half-angle.
    if (hard) {
      EXPECT_TRUE(product);
    }
    if (hard != product) {
      // Only at the far corners of the sector, where the disc is in range along its
      // bearing but the sector's tip passes it by; the smooth form does not see them.
      ++corner;
      EXPECT_LT(c.theta, std::atan2(std::abs(double{o.y}), double{o.x}));
      EXPECT_LT(c.r, std::sqrt(double{o.distance} * o.distance - double{o.radius} * o.radius));
      continue;
    }
    ++compared;
    double last_error = kInf;
    for (double t : temperatures) {
      const double m = SmoothConeMembership(o, c.r, c.theta, 100.0 * t, t);
      ASSERT_GE(m, 0.0);
      ASSERT_LE(m, 1.0);
      const double error = std::abs(m - (hard ? 1.0 : 0.0));
      EXPECT_LE(error, last_error) << "temperature " << t;
      last_error = error;
    }
    EXPECT_LT(last_error, kSmoothLimitTolerance);
  }
  EXPECT_GT(compared, kTrials / 4);
  EXPECT_LT(corner, compared / 10);
}

TEST(ConeSmoothTest, DiffersFromTheHardTestAtTheSectorsCorner) {
  // Documents the limit of the smooth form: r_obs = 50, theta_obs = 0.3 and a disc of
  // radius 10 at distance 55 whose bearing is just inside its tangent half-angle. It is
  // within range along its bearing (45 < 50) and within the tangent half-angle, but
  // the sector's tip passes it at 10.8 > 10: the exact test says outside, the smooth
  // form tends to 1.
  const double d = 55.0, R = 10.0, r = 50.0, theta = 0.3;
  const double bearing = theta + std::asin(R / d) - 0.01;
  const SensedObstacle o = MakeSensedObstacle(d * std::cos(bearing), d * std::sin(bearing), R);
  EXPECT_FALSE(Exact(o, r, theta));
  EXPECT_GT(SmoothConeMembership(o, r, theta, 100.0 * 1e-4, 1e-4), 0.99);
}

TEST(ConeSmoothTest, SmoothWeightMatchesTheTemplateAndItsGradientFiniteDifferences) {
  const ConeObservationSpace cone;
  CaseGenerator gen(16);
  int checked = 0;
  for (double t : {0.05, 0.01}) {
    for (int trial = 0; trial < kTrials / 10; ++trial) {
      const Case c = gen.Next();
      const std::vector<double> params = {c.r, std::min(c.theta, 1.5)};
      double w = -1.0;
      std::vector<double> g(2, std::nan(""));
      ASSERT_TRUE(cone.SmoothWeight(c.obstacle, params, t, &w, g));
      ASSERT_GE(w, 0.0);
      ASSERT_LE(w, 1.0);
      // The cut-off far out of range (weight below 1e-12) is where the value jumps; stay
      // clear of it.
      const double out_of_range = c.obstacle.distance - c.obstacle.radius - params[0];
      if (std::abs(out_of_range - 28.0 * 100.0 * t) < 1.0) continue;
      if (out_of_range < 28.0 * 100.0 * t || c.obstacle.distance <= c.obstacle.radius) {
        EXPECT_NEAR(w, SmoothConeMembership(c.obstacle, params[0], params[1], 100.0 * t, t), 1e-15);
      }
      const double steps[2] = {kRangeStep, kAngleStep};
      for (int k = 0; k < 2; ++k) {
        std::vector<double> plus = params, minus = params;
        plus[k] += steps[k];
        minus[k] -= steps[k];
        double wp = 0.0, wm = 0.0;
        std::vector<double> scratch(2);
        cone.SmoothWeight(c.obstacle, plus, t, &wp, scratch);
        cone.SmoothWeight(c.obstacle, minus, t, &wm, scratch);
        const double fd = (wp - wm) / (2.0 * steps[k]);
        EXPECT_NEAR(g[k], fd, kGradientAbsoluteTolerance + kGradientRelativeTolerance * std::abs(fd))
            << "parameter " << k << " at temperature " << t << ", obstacle (" << c.obstacle.x
            << ", " << c.obstacle.y << ") R " << c.obstacle.radius << ", r " << params[0]
            << ", theta " << params[1];
      }
      if (std::abs(g[0]) + std::abs(g[1]) > 1e-3) ++checked;
    }
  }
  EXPECT_GT(checked, kTrials / 50);  // enough cases with a gradient worth checking
}

}  // namespace
}  // namespace glimpse
