#include "estimators/local_curvature.h"

#include <cmath>
#include <stdexcept>
#include <string>
#include <utility>

namespace glimpse {
namespace {

double Sum(const std::vector<double>& parts) {
  long double total = 0.0L;  // in order: the same parts give the same bits
  for (const double p : parts) total += p;
  return static_cast<double>(total);
}

}  // namespace

LocalCurvature CurvatureByDifferences(const LogLikelihoodParts& parts,
                                      const std::vector<double>& x,
                                      const std::vector<int>& coordinates,
                                      const std::vector<double>& steps) {
  const size_t k = coordinates.size();
  if (steps.size() != k) throw std::invalid_argument("curvature: one step per coordinate");
  for (size_t a = 0; a < k; ++a)
    if (!(std::isfinite(steps[a]) && steps[a] > 0.0))
      throw std::invalid_argument("curvature: the step of coordinate " +
                                  std::to_string(coordinates[a]) + " is not positive");
  LocalCurvature c;
  const auto at = [&](const std::vector<std::pair<size_t, double>>& moves) {
    std::vector<double> p = x;
    for (const auto& [a, sign] : moves) p[coordinates[a]] += sign * steps[a];
    ++c.evaluations;
    return parts(p);
  };
  const std::vector<double> centre = at({});
  const double f0 = Sum(centre);
  const Eigen::Index count = static_cast<Eigen::Index>(centre.size());
  const auto check = [&](const std::vector<double>& values) {
    if (static_cast<Eigen::Index>(values.size()) != count)
      throw std::invalid_argument("curvature: the number of parts changed between points");
    return Sum(values);
  };
  c.hessian = Eigen::MatrixXd::Zero(k, k);
  Eigen::MatrixXd scores(count, k);
  for (size_t a = 0; a < k; ++a) {
    const std::vector<double> plus = at({{a, 1.0}}), minus = at({{a, -1.0}});
    const double h = steps[a];
    c.hessian(a, a) = (check(plus) - 2.0 * f0 + check(minus)) / (h * h);
    for (Eigen::Index t = 0; t < count; ++t) scores(t, a) = (plus[t] - minus[t]) / (2.0 * h);
  }
  for (size_t a = 0; a < k; ++a)
    for (size_t b = a + 1; b < k; ++b) {
      const double corners = check(at({{a, 1.0}, {b, 1.0}})) - check(at({{a, 1.0}, {b, -1.0}})) -
                             check(at({{a, -1.0}, {b, 1.0}})) + check(at({{a, -1.0}, {b, -1.0}}));
      c.hessian(a, b) = c.hessian(b, a) = corners / (4.0 * steps[a] * steps[b]);
    }
  if (count > 0) scores.rowwise() -= scores.colwise().mean();
  c.score_outer = scores.transpose() * scores;
  return c;
}

}  // namespace glimpse
