// Tests for estimators/expected_improvement.h: the log-EI factor against the direct
// formula where that is accurate, against long double everywhere, and across its
// branches.
#include "estimators/expected_improvement.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

namespace glimpse {
namespace {

constexpr double kPi = 3.14159265358979323846;
// log EI against the direct double formula where that is accurate (z >= -12 loses at
// most ~3 digits to cancellation), and against long double everywhere.
constexpr double kLogEiTolerance = 1e-9;

double DirectLogEi(double mean, double sd, double incumbent) {
  const double z = (mean - incumbent) / sd;
  const double cdf = 0.5 * std::erfc(-z / std::sqrt(2.0));
  const double pdf = std::exp(-0.5 * z * z) / std::sqrt(2.0 * kPi);
  return std::log(sd * (z * cdf + pdf));
}

// log(z Phi(z) + phi(z)) in long double: 64-bit mantissa, exponent to 1e-4932, so the
// direct formula keeps ~12 digits down to z = -40 (the cancellation costs ~z^2).
double LongDoubleLogFactor(double z_in) {
  const long double z = z_in;
  const long double cdf = 0.5L * std::erfc(-z / std::sqrt(2.0L));
  const long double pdf =
      std::exp(-0.5L * z * z) / std::sqrt(2.0L * 3.14159265358979323846L);
  return static_cast<double>(std::log(z * cdf + pdf));
}

TEST(LogExpectedImprovementTest, EqualsTheDirectFormulaWhereThatIsAccurate) {
  for (double z = -12.0; z <= 6.0; z += 0.125)
    for (double sd : {0.01, 1.0, 30.0}) {
      const double mean = 2.0 + z * sd;
      EXPECT_NEAR(internal::LogExpectedImprovement(mean, sd, 2.0),
                  DirectLogEi(mean, sd, 2.0),
                  kLogEiTolerance * std::max(1.0, std::abs(DirectLogEi(mean, sd, 2.0))))
          << "z = " << z << ", sd = " << sd;
    }
}

TEST(LogExpectedImprovementTest, StaysFiniteAndAccurateFarBelowTheIncumbent) {
  // The direct double formula underflows to log(0) = -inf by z = -40.
  EXPECT_EQ(DirectLogEi(-40.0, 1.0, 0.0), -std::numeric_limits<double>::infinity());
  const double at40 = internal::LogExpectedImprovementFactor(-40.0);
  EXPECT_TRUE(std::isfinite(at40));
  // Leading asymptotics: -z^2/2 - log(2 pi)/2 - 2 log|z| (+ log(1 - 3/z^2 + ...)).
  EXPECT_NEAR(at40, -800.0 - 0.5 * std::log(2.0 * kPi) - 2.0 * std::log(40.0), 2e-3);
  if constexpr (std::numeric_limits<long double>::digits >= 64) {
    for (double z = -40.0; z <= -1.0; z += 0.25)
      EXPECT_NEAR(internal::LogExpectedImprovementFactor(z), LongDoubleLogFactor(z),
                  kLogEiTolerance * std::abs(LongDoubleLogFactor(z)))
          << "z = " << z;
  }
  EXPECT_TRUE(std::isfinite(internal::LogExpectedImprovementFactor(-1e3)));
  EXPECT_TRUE(std::isfinite(internal::LogExpectedImprovement(-1e6, 1.0, 0.0)));
}

TEST(LogExpectedImprovementTest, IsContinuousAndIncreasingAcrossTheBranches) {
  for (double edge : {-1.0, -25.0}) {
    const double below = internal::LogExpectedImprovementFactor(edge - 1e-9);
    const double above = internal::LogExpectedImprovementFactor(edge + 1e-9);
    EXPECT_NEAR(below, above, 1e-7) << "at z = " << edge;
    EXPECT_LT(below, above);
  }
  double previous = -std::numeric_limits<double>::infinity();
  for (double z = -60.0; z <= 10.0; z += 0.01) {
    const double v = internal::LogExpectedImprovementFactor(z);
    ASSERT_GT(v, previous) << "z = " << z;
    previous = v;
  }
}

TEST(LogExpectedImprovementTest, ZeroSpreadIsThePlainImprovement) {
  EXPECT_DOUBLE_EQ(internal::LogExpectedImprovement(3.0, 0.0, 1.0), std::log(2.0));
  EXPECT_EQ(internal::LogExpectedImprovement(1.0, 0.0, 3.0),
            -std::numeric_limits<double>::infinity());
}

}  // namespace
}  // namespace glimpse
