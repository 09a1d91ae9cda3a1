// A disc obstacle whose centre follows one of three motions.
//
//   static:           c(t) = c0
//   constant velocity c(t) = c0 + v t, reflected off the walls of `box` (the centre
//                     bounces, as in the study game), computed in closed form so any
//                     step can be asked for without replaying the ones before it
//   replayed          c(t) = the logged centre at frame round(t / frame_dt), held at
//                     the last frame past the end of the log
//
// Time t is in the same unit as the dynamics' step h times the step index.
//
//   Obstacle o = Obstacle::Static({320, 240}, 10);
//   Vec2 c = o.CentreAt(42.0);
#pragma once

#include <vector>

#include "models/geometry.h"

namespace glimpse {

struct Box {
  Vec2 min = Vec2::Zero();
  Vec2 max = Vec2::Zero();
  // The yardstick of what a world can hold: noise, radii and tolerances past it are
  // refused as corrupt or mistyped.
  double diagonal() const { return (max - min).norm(); }
};

class Obstacle {
 public:
  enum class Motion { kStatic, kConstantVelocity, kReplayed };

  static Obstacle Static(const Vec2& centre, double radius);
  static Obstacle ConstantVelocity(const Vec2& centre, const Vec2& velocity, double radius,
                                   const Box& box);
  static Obstacle Replayed(std::vector<Vec2> centres, double frame_dt, double radius);

  Vec2 CentreAt(double t) const;

  Motion motion() const { return motion_; }
  double radius() const { return radius_; }
  const Vec2& initial_centre() const { return centre_; }
  const Vec2& velocity() const { return velocity_; }
  const Box& box() const { return box_; }
  const std::vector<Vec2>& track() const { return track_; }
  double frame_dt() const { return frame_dt_; }

 private:
  Motion motion_ = Motion::kStatic;
  Vec2 centre_ = Vec2::Zero();
  Vec2 velocity_ = Vec2::Zero();
  double radius_ = 0.0;
  Box box_;
  std::vector<Vec2> track_;
  double frame_dt_ = 1.0;
};

}  // namespace glimpse
