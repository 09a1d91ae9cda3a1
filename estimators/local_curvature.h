// The curvature of a log-likelihood at a point, by central differences at given steps.
//
// For the coordinates a, b with steps h_a, h_b:
//   H_aa = (f(x + h_a) - 2 f(x) + f(x - h_a)) / h_a^2,
//   H_ab = (f(+h_a, +h_b) - f(+h_a, -h_b) - f(-h_a, +h_b) + f(-h_a, -h_b)) / (4 h_a h_b),
// and each part's (trajectory's) score s_a = (f_part(x + h_a) - f_part(x - h_a)) / (2 h_a),
// from the same evaluations: 1 + 2k + 2k(k - 1) of them for k coordinates. All three are
// exact for a quadratic whatever the steps, so the steps can be of the size of the
// parameter's uncertainty, where the differences are far above rounding. The scores'
// spread is taken about their mean: at the maximum the scores sum to zero and it is
// their plain outer product; elsewhere the mean is the slope of the whole, not spread
// between the parts.
//
// Only for coordinates the likelihood is smooth in: along a threshold parameter (the
// cone's r_obs, theta_obs) it is a staircase, and no step gives it a curvature.
#pragma once

#include <Eigen/Core>
#include <functional>
#include <vector>

namespace glimpse {

// The log-likelihood's parts at a point (one per trajectory); the value is their sum.
using LogLikelihoodParts = std::function<std::vector<double>(const std::vector<double>&)>;

struct LocalCurvature {
  Eigen::MatrixXd hessian;      // k x k, symmetric
  Eigen::MatrixXd score_outer;  // sum over the parts of (s - mean)(s - mean)^T, k x k
  int evaluations = 0;
};

// `coordinates` are indices into x, `steps` (> 0, one per coordinate) their steps; the
// caller keeps x +/- steps inside the domain. Throws std::invalid_argument on a step
// that is not positive and finite, or on parts whose count changes between points.
LocalCurvature CurvatureByDifferences(const LogLikelihoodParts& parts,
                                      const std::vector<double>& x,
                                      const std::vector<int>& coordinates,
                                      const std::vector<double>& steps);

}  // namespace glimpse
