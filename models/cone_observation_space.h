// The cone (circular sector) of range r_obs and half-angle theta_obs around psi.
//
// Exact test: an obstacle is inside when any part of its disc (centre c in the sensor
// frame, radius R) lies in the closed sector S = {p : |p| <= r_obs, |angle(p)| <=
// theta_obs}, i.e. when dist(c, S) <= R. With d = |c| and beta = |angle(c)| (in [0, pi]):
//   d <= R                          inside (the disc covers the apex);
//   beta <= theta_obs               inside iff d - R <= r_obs;
//   otherwise, with e = (cos theta_obs, sin theta_obs) the nearer edge and
//   t = c . e its projection:       t <= 0: outside (the apex is nearest, d > R);
//                                   t <= r_obs: inside iff the distance to the edge
//                                               line, |c x e|, is <= R;
//                                   t > r_obs: inside iff |c - r_obs e| <= R.
// theta_obs is a half-angle in radians in (0, pi]; r_obs > 0 in world units. The angle
// of c is never formed explicitly, so no angle difference can escape wrapping.
//
//   ConeObservationSpace cone;
//   auto m = cone.Bind(std::vector<double>{55.0, 0.392});
//   double w = m->Weight(obstacle);  // 0 or 1
#pragma once

#include <cmath>

#include "models/observation_space.h"

namespace glimpse {

// The exact test above. Templated on the parameter scalar so a later refinement can
// pass Ceres Jets; the result is 0 or 1.
template <typename T>
bool ConeContainsDisc(const SensedObstacle& o, const T& r_obs, const T& cos_theta,
                      const T& sin_theta) {
  using std::abs;
  using std::sqrt;
  const double R = o.radius, cx = o.x, cy = std::abs(double{o.y}), d = o.distance;
  if (d <= R) return true;
  if (T(cx) >= T(d) * cos_theta) return T(d - R) <= r_obs;
  const T t = T(cx) * cos_theta + T(cy) * sin_theta;
  if (t <= T(0.0)) return false;
  if (t <= r_obs) return abs(T(cy) * cos_theta - T(cx) * sin_theta) <= T(R);
  const T ex = T(cx) - r_obs * cos_theta, ey = T(cy) - r_obs * sin_theta;
  return ex * ex + ey * ey <= T(R * R);
}

// Smoothed membership: the product of a sigmoid in range and one in angle,
//   s((r_obs - (d - R)) / tau_r) * s((theta_obs - (beta - asin(R / d))) / tau_theta),
// s the logistic function: the disc's entry range along its bearing and its tangent
// half-angle, softened. As the temperatures go to 0 it tends to the exact test except
// near the sector's far corners (a disc in range along its bearing and within the
// tangent half-angle, which the arc's tip passes by: a region about R wide). It only
// guides the Ceres refinement, which finishes on the exact likelihood. Templated so
// Ceres Jets carry derivatives.
template <typename T>
T SmoothConeMembership(const SensedObstacle& o, const T& r_obs, const T& theta_obs,
                       double tau_r, double tau_theta) {
  using std::exp;
  const double R = o.radius, d = o.distance;
  if (d <= R) return T(1.0);
  const double beta = std::atan2(std::abs(double{o.y}), double{o.x});
  const double entry_angle = beta - std::asin(R / d);
  const T a = (r_obs - T(d - R)) / T(tau_r), b = (theta_obs - T(entry_angle)) / T(tau_theta);
  return T(1.0) / ((T(1.0) + exp(-a)) * (T(1.0) + exp(-b)));
}

class ConeObservationSpace final : public ObservationSpace {
 public:
  std::vector<ParameterSpec> parameters() const override;
  bool MayIntersect(const SensedObstacle& obstacle, std::span<const double> lower,
                    std::span<const double> upper) const override;
  std::unique_ptr<Membership> Bind(std::span<const double> params) const override;
  // Membership only grows with both parameters: inside at the box's lower corner is
  // inside everywhere in it.
  bool AlwaysInside(const SensedObstacle& obstacle, std::span<const double> lower,
                    std::span<const double> upper) const override;
  // Index 0 (r_obs, theta_obs fixed): the range at which the disc first touches the
  // cone; index 1 (theta_obs, r_obs fixed): the half-angle. Both follow from the exact
  // test above and agree with it at the threshold itself (members from it on).
  std::optional<double> MembershipThreshold(const SensedObstacle& obstacle, int index,
                                            std::span<const double> params) const override;
  // temperature t: tau_r = t * 100 world units, tau_theta = t rad (t = 0.01: 1 unit,
  // 0.01 rad).
  bool SmoothWeight(const SensedObstacle& obstacle, std::span<const double> params,
                    double temperature, double* weight,
                    std::span<double> gradient) const override;
  // Every branch of the exact test needs d - R <= r_obs: the widest range is the reach.
  double Reach(std::span<const double> upper) const override { return upper[0]; }
  std::string name() const override { return "cone"; }
};

}  // namespace glimpse
