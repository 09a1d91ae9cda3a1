// Tests for models/obstacle.h: the closed-form bouncing motion against a step-by-step
// simulation, and the replayed track's frame lookup.
#include "models/obstacle.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <random>
#include <stdexcept>
#include <string>
#include <vector>

namespace glimpse {
namespace {

using ::testing::HasSubstr;

// The step-by-step reference accumulates round-off over a few thousand additions.
constexpr double kPositionTolerance = 1e-8;

// Moves a point by v dt per step and reflects it off [lo, hi] (at most one bounce per
// step per axis, so dt |v| must be below the box width).
class BouncingReference {
 public:
  BouncingReference(const Vec2& p, const Vec2& v, const Box& box) : p_(p), v_(v), box_(box) {}
  void Advance(double dt) {
    for (int k = 0; k < 2; ++k) {
      p_[k] += v_[k] * dt;
      if (p_[k] > box_.max[k]) {
        p_[k] = 2.0 * box_.max[k] - p_[k];
        v_[k] = -v_[k];
      } else if (p_[k] < box_.min[k]) {
        p_[k] = 2.0 * box_.min[k] - p_[k];
        v_[k] = -v_[k];
      }
    }
  }
  const Vec2& position() const { return p_; }

 private:
  Vec2 p_, v_;
  Box box_;
};

TEST(ObstacleTest, StaticObstacleNeverMoves) {
  const Obstacle o = Obstacle::Static(Vec2(320, 240), 10.0);
  EXPECT_EQ(o.motion(), Obstacle::Motion::kStatic);
  EXPECT_EQ(o.radius(), 10.0);
  for (double t : {0.0, 1.0, 1e4}) EXPECT_EQ(o.CentreAt(t), Vec2(320, 240));
}

TEST(ObstacleTest, ConstantVelocityBouncesLikeAStepByStepSimulation) {
  const Box box{Vec2(0, 0), Vec2(640, 480)};
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> x(1.0, 639.0), y(1.0, 479.0), speed(-6.0, 6.0);
  for (int trial = 0; trial < 20; ++trial) {
    const Vec2 start(x(rng), y(rng)), velocity(speed(rng), speed(rng));
    const Obstacle o = Obstacle::ConstantVelocity(start, velocity, 10.0, box);
    BouncingReference reference(start, velocity, box);
    constexpr double kDt = 0.25;
    int reversals = 0;  // the reference's direction changes, i.e. bounces
    Vec2 last = start, last_step = velocity;
    for (int step = 1; step <= 4 * 2000; ++step) {
      reference.Advance(kDt);
      const double t = step * kDt;
      const Vec2 c = o.CentreAt(t);
      ASSERT_NEAR(c.x(), reference.position().x(), kPositionTolerance) << "t " << t;
      ASSERT_NEAR(c.y(), reference.position().y(), kPositionTolerance) << "t " << t;
      ASSERT_GE(c.x(), box.min.x());
      ASSERT_LE(c.x(), box.max.x());
      ASSERT_GE(c.y(), box.min.y());
      ASSERT_LE(c.y(), box.max.y());
      const Vec2 step_taken = c - last;
      for (int k = 0; k < 2; ++k) reversals += step_taken[k] * last_step[k] < 0.0;
      last = c;
      last_step = step_taken;
    }
    // 2000 time units at more than 1 unit per time unit cross the box several times.
    if (velocity.cwiseAbs().maxCoeff() > 1.0) {
      EXPECT_GE(reversals, 3) << "trial " << trial;
    }
  }
}

TEST(ObstacleTest, ConstantVelocityHandCase) {
  // From x = 630 moving +4 per unit in [0, 640]: hits the wall at t = 2.5, then back.
  const Obstacle o = Obstacle::ConstantVelocity(Vec2(630, 100), Vec2(4, 0), 5.0,
                                                Box{Vec2(0, 0), Vec2(640, 480)});
  EXPECT_NEAR(o.CentreAt(2.0).x(), 638.0, kPositionTolerance);
  EXPECT_NEAR(o.CentreAt(2.5).x(), 640.0, kPositionTolerance);
  EXPECT_NEAR(o.CentreAt(5.0).x(), 630.0, kPositionTolerance);
  // Across the whole box and off the far wall: 10 + 640 + 640 = 1290 units of travel.
  EXPECT_NEAR(o.CentreAt(1290.0 / 4.0).x(), 640.0, kPositionTolerance);
  EXPECT_NEAR(o.CentreAt(1300.0 / 4.0).x(), 630.0, kPositionTolerance);
  EXPECT_NEAR(o.CentreAt(7.0).y(), 100.0, kPositionTolerance);
}

TEST(ObstacleTest, ReplayedObstacleLooksUpTheNearestFrameAndHoldsTheLast) {
  const std::vector<Vec2> track = {Vec2(0, 0), Vec2(1, 2), Vec2(3, 5)};
  const Obstacle o = Obstacle::Replayed(track, 2.0, 4.0);
  EXPECT_EQ(o.motion(), Obstacle::Motion::kReplayed);
  EXPECT_EQ(o.initial_centre(), track[0]);
  EXPECT_EQ(o.CentreAt(0.0), track[0]);
  EXPECT_EQ(o.CentreAt(0.9), track[0]);   // frame round(0.45) = 0
  EXPECT_EQ(o.CentreAt(1.1), track[1]);   // frame round(0.55) = 1
  EXPECT_EQ(o.CentreAt(2.0), track[1]);
  EXPECT_EQ(o.CentreAt(4.0), track[2]);
  EXPECT_EQ(o.CentreAt(5.0), track[2]);   // past the end: the last frame
  EXPECT_EQ(o.CentreAt(1e6), track[2]);
  EXPECT_EQ(o.CentreAt(-3.0), track[0]);  // before the start: the first frame
}

TEST(ObstacleTest, ReplayedObstacleRejectsAnEmptyTrackOrFrameStep) {
  try {
    Obstacle::Replayed({}, 1.0, 1.0);
    FAIL() << "empty track accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_THAT(std::string(e.what()), HasSubstr("empty track"));
  }
  try {
    Obstacle::Replayed({Vec2(0, 0)}, 0.0, 1.0);
    FAIL() << "frame_dt = 0 accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_THAT(std::string(e.what()), HasSubstr("frame_dt"));
  }
}

}  // namespace
}  // namespace glimpse
