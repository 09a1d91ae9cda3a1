#include "models/obstacle.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace glimpse {
namespace {

// Position of a point bouncing between lo and hi: a triangle wave of period 2 (hi-lo).
double Reflect(double x, double lo, double hi) {
  const double span = hi - lo;
  if (span <= 0.0) return lo;
  double u = std::fmod(x - lo, 2.0 * span);
  if (u < 0.0) u += 2.0 * span;
  return lo + (u <= span ? u : 2.0 * span - u);
}

}  // namespace

Obstacle Obstacle::Static(const Vec2& centre, double radius) {
  Obstacle o;
  o.centre_ = centre;
  o.radius_ = radius;
  return o;
}

Obstacle Obstacle::ConstantVelocity(const Vec2& centre, const Vec2& velocity,
                                    double radius, const Box& box) {
  Obstacle o = Static(centre, radius);
  o.motion_ = Motion::kConstantVelocity;
  o.velocity_ = velocity;
  o.box_ = box;
  return o;
}

Obstacle Obstacle::Replayed(std::vector<Vec2> centres, double frame_dt, double radius) {
  if (centres.empty()) throw std::invalid_argument("replayed obstacle: empty track");
  if (!(frame_dt > 0.0)) throw std::invalid_argument("replayed obstacle: frame_dt <= 0");
  Obstacle o = Static(centres.front(), radius);
  o.motion_ = Motion::kReplayed;
  o.track_ = std::move(centres);
  o.frame_dt_ = frame_dt;
  return o;
}

Vec2 Obstacle::CentreAt(double t) const {
  switch (motion_) {
    case Motion::kStatic:
      return centre_;
    case Motion::kConstantVelocity: {
      const Vec2 free = centre_ + velocity_ * t;
      return Vec2(Reflect(free.x(), box_.min.x(), box_.max.x()),
                  Reflect(free.y(), box_.min.y(), box_.max.y()));
    }
    case Motion::kReplayed: {
      const double frame = std::round(t / frame_dt_);
      const auto last = static_cast<double>(track_.size() - 1);
      return track_[static_cast<size_t>(std::clamp(frame, 0.0, last))];
    }
  }
  return centre_;
}

}  // namespace glimpse
