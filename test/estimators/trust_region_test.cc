// Tests for estimators/trust_region.h: the edge's grow/shrink rule on a hand-made
// sequence, TuRBO's default failure tolerance, and which points the GP sees.
#include "estimators/trust_region.h"

#include <gtest/gtest.h>

#include <vector>

namespace glimpse {
namespace {

TEST(TrustRegionTest, DoublesAfterSuccessesAndHalvesAfterFailures) {
  BayesianOptimization::Options o;
  o.trust_region_initial_length = 0.5;
  o.trust_region_max_length = 1.0;
  o.trust_region_min_length = 0.05;
  o.trust_region_success_tolerance = 2;
  o.trust_region_failure_tolerance = 3;
  internal::TrustRegion region(o, 2);
  struct Step {
    bool success;
    double length;  // expected after it
  };
  // S S doubles; a further S S is capped; F F S F F F: the success resets the count;
  // then F F F halvings down to the collapse.
  const std::vector<Step> steps = {
      {true, 0.5},    {true, 1.0},    {true, 1.0},   {true, 1.0},   {false, 1.0},
      {false, 1.0},   {true, 1.0},    {false, 1.0},  {false, 1.0},  {false, 0.5},
      {true, 0.5},    {false, 0.5},   {false, 0.5},  {false, 0.25}, {false, 0.25},
      {false, 0.25},  {false, 0.125}, {false, 0.125}, {false, 0.125}, {false, 0.0625},
      {false, 0.0625}, {false, 0.0625}, {false, 0.03125}};
  for (size_t i = 0; i < steps.size(); ++i) {
    EXPECT_FALSE(region.collapsed()) << "before step " << i;
    region.Record(steps[i].success);
    EXPECT_EQ(region.length(), steps[i].length) << "after step " << i;
  }
  EXPECT_TRUE(region.collapsed());
  EXPECT_EQ(region.doublings(), 1);  // the capped one does not count
  EXPECT_EQ(region.halvings(), 5);
}

TEST(TrustRegionTest, DefaultFailureToleranceIsTuRBOs) {
  const BayesianOptimization::Options o;  // trust_region_failure_tolerance = 0
  EXPECT_EQ(internal::TrustRegion(o, 1).failure_tolerance(), 4);
  EXPECT_EQ(internal::TrustRegion(o, 3).failure_tolerance(), 4);
  EXPECT_EQ(internal::TrustRegion(o, 6).failure_tolerance(), 6);
}

TEST(TrustRegionTest, TheGpSeesTheNearbyPointsNearestFirst) {
  // A box of half-width 0.1 about (0.5, 0.5); fit factor 2 reaches 0.2 in the max norm.
  const std::vector<Eigen::VectorXd> points = {
      Eigen::Vector2d(0.5, 0.5),   Eigen::Vector2d(0.9, 0.9),  // 0: centre, 1: far
      Eigen::Vector2d(0.65, 0.5),  Eigen::Vector2d(0.5, 0.31),  // 2, 3: inside 2x
      Eigen::Vector2d(0.75, 0.45), Eigen::Vector2d(0.55, 0.55)};  // 4: outside, 5: in box
  const Eigen::Vector2d centre(0.5, 0.5), lo(0.4, 0.4), width(0.2, 0.2);
  EXPECT_EQ(internal::NearbyPoints(points, centre, lo, width, 2.0, 0, 100),
            (std::vector<int>{0, 2, 3, 5}));
  // At most 3: the farthest of those (3, at 1.9 half-widths) goes.
  EXPECT_EQ(internal::NearbyPoints(points, centre, lo, width, 2.0, 0, 3),
            (std::vector<int>{0, 2, 5}));
  // At least 5: the nearest outside (4, at 2.5) comes in.
  EXPECT_EQ(internal::NearbyPoints(points, centre, lo, width, 2.0, 5, 100),
            (std::vector<int>{0, 2, 3, 4, 5}));
  // A box clipped by the unit box: its side towards 0 has half-width 0.05, so a point
  // 0.15 below the centre is 3 of those away, one 0.15 above only 1.5.
  const std::vector<Eigen::VectorXd> edge = {Eigen::Vector2d(0.05, 0.5),
                                             Eigen::Vector2d(0.2, 0.5),
                                             Eigen::Vector2d(0.35, 0.5)};
  EXPECT_EQ(internal::NearbyPoints(edge, Eigen::Vector2d(0.2, 0.5),
                                   Eigen::Vector2d(0.15, 0.4), Eigen::Vector2d(0.15, 0.2),
                                   2.0, 0, 100),
            (std::vector<int>{1, 2}));
}

}  // namespace
}  // namespace glimpse
