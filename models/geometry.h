// Planar geometry shared by every factor.
//
// Conventions: positions in world units (the paper's pixels), angles in radians
// measured counter-clockwise from the +x axis. Every angle difference in glimpse goes
// through WrapAngle, which maps to the half-open interval (-pi, pi]; the paper's
// published code never wrapped, so a heading of 3.1 and a goal bearing of -3.1 looked
// 6.2 rad apart instead of 0.08.
//
//   double turn = glimpse::WrapAngle(desired - heading);  // in (-pi, pi]
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <numbers>

namespace glimpse {

using Vec2 = Eigen::Vector2d;

inline constexpr double kPi = std::numbers::pi;

// Maps any finite angle to (-pi, pi]. Templated so Ceres Jets pass through.
template <typename T>
T WrapAngle(const T& angle) {
  using std::floor;
  const T two_pi = T(2.0 * kPi);
  T wrapped = angle - two_pi * floor((angle + T(kPi)) / two_pi);  // in [-pi, pi)
  if (wrapped <= T(-kPi)) wrapped += two_pi;
  return wrapped;
}

// A frame at `origin` rotated by `heading` (x forward), with its trigonometry taken
// once: the engine expresses every obstacle of a step in the same frame.
class LocalFrame {
 public:
  LocalFrame(const Vec2& origin, double heading)
      : origin_(origin), c_(std::cos(heading)), s_(std::sin(heading)) {}
  Vec2 operator()(const Vec2& point) const {
    return Rotate(point - origin_);
  }
  // A direction (a displacement, not a point): rotated only.
  Vec2 Rotate(const Vec2& d) const { return Vec2(c_ * d.x() + s_ * d.y(), -s_ * d.x() + c_ * d.y()); }
  // The inverse of Rotate: a direction in this frame back in the world's.
  Vec2 Unrotate(const Vec2& d) const { return Vec2(c_ * d.x() - s_ * d.y(), s_ * d.x() + c_ * d.y()); }

 private:
  Vec2 origin_;
  double c_, s_;
};

}  // namespace glimpse
