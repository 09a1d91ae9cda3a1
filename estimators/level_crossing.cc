#include "estimators/level_crossing.h"

#include <boost/math/tools/toms748_solve.hpp>
#include <cmath>
#include <cstdint>
#include <utility>

namespace glimpse {
namespace {

// Enough for a bracket to shrink from the whole double range to any resolution.
constexpr std::uintmax_t kMaxIterations = 200;

}  // namespace

double LevelCrossing(const std::function<double(double)>& f, double level, double inside,
                     double f_inside, double outside, double f_outside, double resolution,
                     int* evaluations) {
  auto g = [&](double v) {
    if (evaluations != nullptr) ++*evaluations;
    return f(v) - level;
  };
  // Interpolation needs finite values: bisect until the outside one is.
  while (!std::isfinite(f_outside) && std::abs(outside - inside) > resolution) {
    const double mid = 0.5 * (inside + outside);
    const double value = g(mid) + level;
    (value >= level ? inside : outside) = mid;
    (value >= level ? f_inside : f_outside) = value;
  }
  if (f_inside == level || std::abs(outside - inside) <= resolution) return inside;
  auto narrow = [resolution](double a, double b) { return std::abs(b - a) <= resolution; };
  std::uintmax_t iterations = kMaxIterations;
  const bool rising = inside > outside;  // the inside end is the upper one
  const double a = rising ? outside : inside, b = rising ? inside : outside;
  const double fa = (rising ? f_outside : f_inside) - level;
  const double fb = (rising ? f_inside : f_outside) - level;
  const std::pair<double, double> bracket =
      boost::math::tools::toms748_solve(g, a, b, fa, fb, narrow, iterations);
  // An exact zero collapses the bracket onto it; otherwise the sign change stays
  // between the ends, with the inside one where it started.
  return rising ? bracket.second : bracket.first;
}

}  // namespace glimpse
