#include "models/cone_observation_space.h"

#include <ceres/jet.h>

#include <algorithm>
#include <limits>
#include <stdexcept>
#include <string>

#include "models/error_text.h"
#include "models/geometry.h"

namespace glimpse {
namespace {

// The exact test of the header without branches: the engine calls this on every
// candidate of a trajectory at once, and data-dependent branches would mispredict on
// most of them. Compiled for AVX2 too and picked at load time, since it is the
// engine's innermost loop.
__attribute__((target_clones("avx2", "default"))) void ConeWeights(
    const SensedObstacle* obstacles, size_t n, double r, double c, double s, double* weights) {
  for (size_t i = 0; i < n; ++i) {
    const SensedObstacle& o = obstacles[i];
    const double R = o.radius, cx = o.x, cy = std::abs(double{o.y}), d = o.distance;
    const double t = cx * c + cy * s;
    const double ex = cx - r * c, ey = cy - r * s;
    const bool apex = d <= R;
    const bool wedge = cx >= d * c;
    const bool edge = (t > 0.0) & (t <= r) & (std::abs(cy * c - cx * s) <= R);
    const bool tip = (t > r) & (ex * ex + ey * ey <= R * R);
    const bool beyond_edge = !wedge;
    const bool inside = apex | (wedge & (d - R <= r)) | (beyond_edge & (edge | tip));
    weights[i] = inside ? 1.0 : 0.0;
  }
}

class ConeMembership final : public Membership {
 public:
  ConeMembership(double r_obs, double theta_obs)
      : r_(r_obs), cos_(std::cos(theta_obs)), sin_(std::sin(theta_obs)) {}

  double Weight(const SensedObstacle& o) const override {
    return ConeContainsDisc(o, r_, cos_, sin_) ? 1.0 : 0.0;
  }
  void Weights(std::span<const SensedObstacle> obstacles,
               std::span<double> weights) const override {
    ConeWeights(obstacles.data(), obstacles.size(), r_, cos_, sin_, weights.data());
  }

 private:
  double r_, cos_, sin_;
};

void CheckCone(double r_obs, double theta_obs) {
  if (!(r_obs > 0.0) || !std::isfinite(r_obs))
    throw std::invalid_argument("r_obs = " + ShownNumber(r_obs) + "; must be > 0");
  if (!(theta_obs > 0.0 && theta_obs <= kPi))
    throw std::invalid_argument("theta_obs = " + ShownNumber(theta_obs) +
                                "; must be in (0, pi]");
}

}  // namespace

std::vector<ParameterSpec> ConeObservationSpace::parameters() const {
  // Default search box: wide enough for every paper scenario and the range
  // r_obs in [15, 120], theta_obs in [0.15, 1.2] with a margin; the engine's cost grows
  // with the widest cone, so a user who knows more should narrow it.
  return {{"r_obs", 10.0, 125.0, "range of the cone, world units", ParameterKind::kThreshold},
          {"theta_obs", 0.1, 1.25, "half-angle of the cone, radians", ParameterKind::kThreshold}};
}

bool ConeObservationSpace::MayIntersect(const SensedObstacle& obstacle,
                                        std::span<const double> /*lower*/,
                                        std::span<const double> upper) const {
  // Membership only grows with r_obs and theta_obs, so the widest cone decides. The
  // engine asks about one box for every obstacle of every step: keep its trig.
  thread_local double last_theta = -1.0, last_cos = 1.0, last_sin = 0.0;
  if (upper[1] != last_theta) {
    last_theta = upper[1];
    last_cos = std::cos(last_theta);
    last_sin = std::sin(last_theta);
  }
  return ConeContainsDisc(obstacle, upper[0], last_cos, last_sin);
}

bool ConeObservationSpace::AlwaysInside(const SensedObstacle& obstacle,
                                        std::span<const double> lower,
                                        std::span<const double> /*upper*/) const {
  return ConeContainsDisc(obstacle, lower[0], std::cos(lower[1]), std::sin(lower[1]));
}

std::optional<double> ConeObservationSpace::MembershipThreshold(
    const SensedObstacle& o, int index, std::span<const double> params) const {
  constexpr double kInf = std::numeric_limits<double>::infinity();
  const double R = o.radius, cx = o.x, cy = std::abs(double{o.y}), d = o.distance;
  if (d <= R) return -kInf;
  const double beta = std::atan2(cy, cx);  // in [0, pi]
  if (index == 0) {
    const double theta = params[1], c = std::cos(theta), s = std::sin(theta);
    if (cx >= d * c) return d - R;
    const double t = cx * c + cy * s, dist = std::abs(cy * c - cx * s);
    if (t <= 0.0 || dist > R) return kInf;
    return std::max(0.0, t - std::sqrt(R * R - dist * dist));
  }
  if (index == 1) {
    const double r = params[0];
    if (d - R > r) return kInf;
    // Largest angular offset beyond the edge at which a sector of range r still
    // touches the disc: tangency if the tangent point is in range, else the tip. The
    // exact test's edge and tip branches use the centre itself, not the stored
    // (single-precision) distance, so this does too.
    const double dc = std::hypot(cx, cy);
    const double tangent = std::sqrt(std::max(dc * dc - R * R, 0.0));
    const double offset =
        tangent <= r ? std::asin(std::min(R / dc, 1.0))
                     : std::acos(std::clamp((dc * dc + r * r - R * R) / (2 * dc * r), -1.0, 1.0));
    return std::max(0.0, beta - offset);
  }
  return std::nullopt;
}

bool ConeObservationSpace::SmoothWeight(const SensedObstacle& o, std::span<const double> params,
                                        double temperature, double* weight,
                                        std::span<double> gradient) const {
  // Out of range by more than 28 temperatures: the range gate is below 1e-12, and
  // the trigonometry of the angle gate is not worth taking.
  if (params[0] - (o.distance - o.radius) < -28.0 * 100.0 * temperature && o.distance > o.radius) {
    *weight = 0.0;
    gradient[0] = gradient[1] = 0.0;
    return true;
  }
  using Jet = ceres::Jet<double, 2>;
  const Jet r(params[0], 0), theta(params[1], 1);
  const Jet m = SmoothConeMembership(o, r, theta, 100.0 * temperature, temperature);
  *weight = m.a;
  gradient[0] = m.v[0];
  gradient[1] = m.v[1];
  return true;
}

std::unique_ptr<Membership> ConeObservationSpace::Bind(
    std::span<const double> params) const {
  CheckCone(params[0], params[1]);
  return std::make_unique<ConeMembership>(params[0], params[1]);
}

}  // namespace glimpse
