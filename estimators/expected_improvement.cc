#include "estimators/expected_improvement.h"

#include <cmath>
#include <limits>

namespace glimpse::internal {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kSqrt2 = 1.41421356237309504880;
constexpr double kHalfLog2Pi = 0.91893853320467274178;  // log(2 pi) / 2
constexpr double kSqrtHalfPi = 1.25331413731550025121;  // sqrt(pi / 2)
// Below z = -kSeriesThreshold the EI factor uses the asymptotic series; there its
// terms shrink by (2k + 1) / z^2 <= 25 / 625 = 1 / 25 each (k < kSeriesTerms), so
// kSeriesTerms reach 1e-16.
constexpr double kSeriesThreshold = 25.0;
constexpr int kSeriesTerms = 12;

}  // namespace

double LogExpectedImprovementFactor(double z) {
  if (std::isnan(z)) return z;
  if (z > -1.0) {
    const double cdf = 0.5 * std::erfc(-z / kSqrt2);
    const double pdf = std::exp(-0.5 * z * z - kHalfLog2Pi);
    return std::log(z * cdf + pdf);
  }
  // z Phi(z) + phi(z) = phi(z) (1 - t R(t)), t = -z, R(t) = Phi(-t) / phi(t) (Mills).
  const double t = -z;
  double log_one_minus_tr;
  if (t <= kSeriesThreshold) {
    const double x = t / kSqrt2;
    const double mills = kSqrtHalfPi * std::exp(x * x) * std::erfc(x);  // erfcx form
    log_one_minus_tr = std::log1p(-t * mills);
  } else {
    // 1 - t R(t) = 1/t^2 - 3/t^4 + 15/t^6 - ... = (1/t^2)(1 - 3/t^2 + 15/t^4 - ...).
    const double inv_t2 = 1.0 / (t * t);
    double sum = 0.0, term = 1.0;
    for (int k = 1; k <= kSeriesTerms; ++k) {
      sum += term;
      term *= -(2.0 * k + 1.0) * inv_t2;
    }
    log_one_minus_tr = -2.0 * std::log(t) + std::log(sum);
  }
  return -0.5 * z * z - kHalfLog2Pi + log_one_minus_tr;
}

double LogExpectedImprovement(double mean, double sd, double incumbent) {
  if (!(sd > 0.0)) {
    const double gain = mean - incumbent;
    return gain > 0.0 ? std::log(gain) : -kInf;
  }
  return std::log(sd) + LogExpectedImprovementFactor((mean - incumbent) / sd);
}

}  // namespace glimpse::internal
