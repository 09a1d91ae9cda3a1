// The trust region of BayesianOptimization (bayesian_optimization.h), after TuRBO
// (Eriksson et al. 2019): a box about the best observation whose edge grows after
// successes and shrinks after failures, and the choice of the points the GP is fitted
// to inside it. Lengths are fractions of the unit box.
//
//   internal::TrustRegion region(options, dim);
//   region.Record(value > best);  // after every evaluation
//   if (region.collapsed()) ...   // the edge fell below trust_region_min_length
#pragma once

#include <Eigen/Dense>
#include <vector>

#include "estimators/bayesian_optimization.h"

namespace glimpse::internal {

// The trust region's edge (TuRBO's rule): after trust_region_success_tolerance
// successes in a row it doubles (capped at trust_region_max_length), after
// failure_tolerance failures in a row it halves; either resets both counts.
class TrustRegion {
 public:
  TrustRegion(const BayesianOptimization::Options& options, int dim);
  void Record(bool success);  // one evaluation: did it beat the best observation?
  double length() const { return length_; }
  bool collapsed() const { return length_ < min_length_; }
  int halvings() const { return halvings_; }
  int doublings() const { return doublings_; }
  int failure_tolerance() const { return failure_tolerance_; }

 private:
  double length_, min_length_, max_length_;
  int success_tolerance_, failure_tolerance_;
  int successes_ = 0, failures_ = 0, halvings_ = 0, doublings_ = 0;
};

// The indices (ascending) of the points the trust region's GP sees: those within
// fit_factor x the box's half-widths of its centre (max norm; each side of the box its
// own half-width, the box being clipped to the unit box), the nearest max_points of
// them, and at least the nearest min_points wherever they are.
std::vector<int> NearbyPoints(const std::vector<Eigen::VectorXd>& points,
                              const Eigen::VectorXd& centre, const Eigen::VectorXd& box_lo,
                              const Eigen::VectorXd& box_width, double fit_factor,
                              int min_points, int max_points);

}  // namespace glimpse::internal
