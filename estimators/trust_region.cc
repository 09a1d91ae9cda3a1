#include "estimators/trust_region.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

namespace glimpse::internal {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

}  // namespace

std::vector<int> NearbyPoints(const std::vector<Eigen::VectorXd>& points,
                              const Eigen::VectorXd& centre, const Eigen::VectorXd& box_lo,
                              const Eigen::VectorXd& box_width, double fit_factor,
                              int min_points, int max_points) {
  // Distance from the centre in the max norm, in units of the box's half-widths
  // (each side's own, the box being clipped to the unit box).
  const int n = static_cast<int>(points.size()), d = static_cast<int>(centre.size());
  std::vector<std::pair<double, int>> order(n);
  for (int i = 0; i < n; ++i) {
    double r = 0.0;
    for (int k = 0; k < d; ++k) {
      const double delta = points[i](k) - centre(k);
      const double half = delta < 0.0 ? centre(k) - box_lo(k)
                                      : box_lo(k) + box_width(k) - centre(k);
      r = std::max(r, half > 0.0 ? std::abs(delta) / half : (delta == 0.0 ? 0.0 : kInf));
    }
    order[i] = {r, i};
  }
  std::sort(order.begin(), order.end());  // ties by index: the same run on any machine
  int count = 0;
  while (count < n && order[count].first <= fit_factor) ++count;
  count = std::min(std::max(count, std::min(min_points, n)), std::min(max_points, n));
  std::vector<int> used(count);
  for (int r = 0; r < count; ++r) used[r] = order[r].second;
  std::sort(used.begin(), used.end());
  return used;
}

TrustRegion::TrustRegion(const BayesianOptimization::Options& o, int dim)
    : length_(o.trust_region_initial_length),
      min_length_(o.trust_region_min_length),
      max_length_(o.trust_region_max_length),
      success_tolerance_(o.trust_region_success_tolerance),
      failure_tolerance_(o.trust_region_failure_tolerance > 0
                             ? o.trust_region_failure_tolerance
                             : std::max(4, dim)) {}

void TrustRegion::Record(bool success) {
  if (success) {
    failures_ = 0;
    if (++successes_ >= success_tolerance_) {
      successes_ = 0;
      if (length_ < max_length_) ++doublings_;
      length_ = std::min(2.0 * length_, max_length_);
    }
  } else {
    successes_ = 0;
    if (++failures_ >= failure_tolerance_) {
      failures_ = 0;
      ++halvings_;
      length_ *= 0.5;
    }
  }
}

}  // namespace glimpse::internal
