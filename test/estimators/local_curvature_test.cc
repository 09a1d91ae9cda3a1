// Central differences of estimators/local_curvature.h against a log-likelihood whose
// Hessian and scores are known: a sum of quadratics, one per part, exact whatever the
// steps.
#include "estimators/local_curvature.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <stdexcept>
#include <vector>

namespace glimpse {
namespace {

// Part t: -(x - m_t)^T A (x - m_t) / 2 over coordinates 0 and 2 of a 3-vector (1 is a
// bystander the differences must leave alone), plus a cubic term in coordinate 1 only.
struct Quadratics {
  Eigen::Matrix2d a;
  std::vector<Eigen::Vector2d> centres;

  std::vector<double> operator()(const std::vector<double>& x) const {
    std::vector<double> parts;
    for (const Eigen::Vector2d& m : centres) {
      const Eigen::Vector2d d(x[0] - m(0), x[2] - m(1));
      parts.push_back(-0.5 * d.dot(a * d) + x[1] * x[1] * x[1]);
    }
    return parts;
  }
};

Quadratics Example() {
  Quadratics q;
  q.a << 4.0, 1.5, 1.5, 2.0;
  q.centres = {{1.0, -2.0}, {1.5, -1.0}, {0.2, -2.5}};
  return q;
}

TEST(LocalCurvatureTest, RecoversTheHessianAndTheScoresOfQuadratics) {
  const Quadratics q = Example();
  const std::vector<double> x = {0.7, 3.0, -1.4};
  // Steps far from infinitesimal: central differences are exact for a quadratic.
  const LocalCurvature c = CurvatureByDifferences(q, x, {0, 2}, {0.3, 0.8});
  const double n = static_cast<double>(q.centres.size());
  ASSERT_EQ(c.hessian.rows(), 2);
  for (int i = 0; i < 2; ++i)
    for (int j = 0; j < 2; ++j) EXPECT_NEAR(c.hessian(i, j), -n * q.a(i, j), 1e-9) << i << j;
  // Scores s_t = -A (x - m_t); their spread about the mean, by hand.
  std::vector<Eigen::Vector2d> scores;
  Eigen::Vector2d mean = Eigen::Vector2d::Zero();
  for (const Eigen::Vector2d& m : q.centres) {
    scores.push_back(-q.a * (Eigen::Vector2d(x[0], x[2]) - m));
    mean += scores.back() / n;
  }
  Eigen::Matrix2d spread = Eigen::Matrix2d::Zero();
  for (const Eigen::Vector2d& s : scores) spread += (s - mean) * (s - mean).transpose();
  for (int i = 0; i < 2; ++i)
    for (int j = 0; j < 2; ++j) EXPECT_NEAR(c.score_outer(i, j), spread(i, j), 1e-9) << i << j;
  // The centre, 2 per coordinate, 4 per pair.
  EXPECT_EQ(c.evaluations, 1 + 4 + 4);
}

TEST(LocalCurvatureTest, RefusesBadStepsAndChangingParts) {
  const Quadratics q = Example();
  const std::vector<double> x = {0.0, 0.0, 0.0};
  EXPECT_THROW(CurvatureByDifferences(q, x, {0}, {0.0}), std::invalid_argument);
  EXPECT_THROW(CurvatureByDifferences(q, x, {0}, {std::nan("")}), std::invalid_argument);
  EXPECT_THROW(CurvatureByDifferences(q, x, {0, 2}, {0.1}), std::invalid_argument);
  const LogLikelihoodParts changing = [](const std::vector<double>& p) {
    return std::vector<double>(p[0] > 0.0 ? 2 : 1, -p[0] * p[0]);
  };
  EXPECT_THROW(CurvatureByDifferences(changing, x, {0}, {0.1}), std::invalid_argument);
}

}  // namespace
}  // namespace glimpse
