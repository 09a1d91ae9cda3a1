// Tests for models/cone_observation_space.h: the exact disc-in-sector test against a
// brute-force geometric check, the branchless batch path, parameter validation and
// the conservative candidate test.
#include "models/cone_observation_space.h"

#include "models/geometry.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

namespace glimpse {
namespace {

using ::testing::HasSubstr;

// Cases whose answer changes when the obstacle radius moves by this much are skipped:
// the brute force cannot decide them and the float inputs cannot either.
constexpr double kBoundaryMargin = 1e-3;
// Spacing of the samples on the sector's boundary; below the margin so the brute force
// is decisive outside it (see BruteForce).
constexpr double kBoundarySpacing = 0.5 * kBoundaryMargin;

struct Cone {
  double r, theta;
};

bool InSector(double px, double py, const Cone& cone) {
  return std::hypot(px, py) <= cone.r && std::abs(std::atan2(py, px)) <= cone.theta;
}

// Brute force for "does the disc (centre (cx, cy), radius R) meet the closed sector?".
// Every witness below is a true common point, so a "yes" is never wrong. For "no" the
// sector-boundary samples are what makes it decisive: if the disc centre lies outside
// the sector, the nearest sector point is on its boundary, and some sample lies within
// kBoundarySpacing of it, so any disc reaching kBoundarySpacing further than the true
// distance is found. The dense grid and the boundary circle of the disc are additional
// witnesses, sampled from the obstacle's side.
class BruteForce {
 public:
  BruteForce(double cx, double cy, const Cone& cone) : cx_(cx), cy_(cy), cone_(cone) {
    centre_inside_ = InSector(cx, cy, cone);
    double nearest2 = std::numeric_limits<double>::infinity();
    auto visit = [&](double px, double py) {
      const double dx = px - cx, dy = py - cy;
      nearest2 = std::min(nearest2, dx * dx + dy * dy);
    };
    visit(0.0, 0.0);
    const double ce = std::cos(cone.theta), se = std::sin(cone.theta);
    const int edge_samples = static_cast<int>(std::ceil(cone.r / kBoundarySpacing));
    for (int i = 0; i <= edge_samples; ++i) {
      const double s = cone.r * i / edge_samples;
      visit(s * ce, s * se);
      visit(s * ce, -s * se);
    }
    // The arc, by small rotations, re-anchored on exact trigonometry every kAnchor steps.
    constexpr int kAnchor = 256;
    const int arc_samples = static_cast<int>(std::ceil(2 * cone.theta * cone.r / kBoundarySpacing));
    const double step = 2 * cone.theta / arc_samples;
    const double cs = std::cos(step), ss = std::sin(step);
    double px = 0.0, py = 0.0;
    for (int i = 0; i <= arc_samples; ++i) {
      if (i % kAnchor == 0) {
        const double a = -cone.theta + step * i;
        px = cone.r * std::cos(a);
        py = cone.r * std::sin(a);
      } else {
        const double nx = cs * px - ss * py;
        py = ss * px + cs * py;
        px = nx;
      }
      visit(px, py);
    }
    nearest_boundary_ = std::sqrt(nearest2);
  }

  bool Intersects(double radius) const {
    if (centre_inside_ || nearest_boundary_ <= radius) return true;
    // Witnesses from the obstacle's side: a grid inside the disc and its boundary circle.
    constexpr int kGrid = 40, kCircle = 720;
    for (int i = 0; i <= kGrid; ++i) {
      for (int j = 0; j <= kGrid; ++j) {
        const double px = cx_ - radius + 2 * radius * i / kGrid;
        const double py = cy_ - radius + 2 * radius * j / kGrid;
        if (std::hypot(px - cx_, py - cy_) <= radius && InSector(px, py, cone_)) return true;
      }
    }
    for (int k = 0; k < kCircle; ++k) {
      const double a = 2 * kPi * k / kCircle;
      if (InSector(cx_ + radius * std::cos(a), cy_ + radius * std::sin(a), cone_)) return true;
    }
    return false;
  }

 private:
  double cx_, cy_;
  Cone cone_;
  bool centre_inside_;
  double nearest_boundary_;
};

std::unique_ptr<Membership> BindCone(double r, double theta) {
  return ConeObservationSpace().Bind(std::vector<double>{r, theta});
}

TEST(ConeObservationSpaceTest, ParametersAreRangeThenHalfAngle) {
  const auto specs = ConeObservationSpace().parameters();
  ASSERT_EQ(specs.size(), 2u);
  EXPECT_EQ(specs[0].name, "r_obs");
  EXPECT_EQ(specs[1].name, "theta_obs");
  EXPECT_LT(specs[0].lower, specs[0].upper);
  EXPECT_LT(specs[1].lower, specs[1].upper);
}

TEST(ConeObservationSpaceTest, WeightMatchesBruteForceOnRandomObstacles) {
  std::mt19937_64 rng(2024);
  std::uniform_real_distribution<double> pos(-150.0, 150.0), rad(0.5, 20.0), range(5.0, 125.0),
      half_angle(0.05, kPi);
  int compared = 0, inside = 0;
  for (int trial = 0; trial < 400; ++trial) {
    const Cone cone{range(rng), half_angle(rng)};
    const auto membership = BindCone(cone.r, cone.theta);
    // Obstacles near the cone are the interesting ones: draw them from a box around it.
    const double x = pos(rng) * cone.r / 150.0 * 1.3, y = pos(rng) * cone.r / 150.0 * 1.3;
    const SensedObstacle o = MakeSensedObstacle(x, y, rad(rng));
    // The brute force sees exactly the (single precision) obstacle the test sees.
    const BruteForce brute(o.x, o.y, cone);
    const bool shrunk = brute.Intersects(o.radius - kBoundaryMargin);
    const bool grown = brute.Intersects(o.radius + kBoundaryMargin);
    if (shrunk != grown) continue;
    ++compared;
    inside += shrunk;
    EXPECT_EQ(membership->Weight(o), shrunk ? 1.0 : 0.0)
        << "obstacle (" << o.x << ", " << o.y << ") radius " << o.radius << ", cone r "
        << cone.r << " theta " << cone.theta;
  }
  // The draw must exercise both outcomes substantially.
  EXPECT_GT(compared, 380);
  EXPECT_GT(inside, 80);
  EXPECT_GT(compared - inside, 80);
}

TEST(ConeObservationSpaceTest, WeightMatchesBruteForceNearTheEdges) {
  // Obstacles placed close to the cone's edge lines and tip, where the branches differ.
  std::mt19937_64 rng(99);
  std::uniform_real_distribution<double> unit(0.0, 1.0), offset(-4.0, 4.0);
  int compared = 0;
  for (int trial = 0; trial < 300; ++trial) {
    const Cone cone{20.0 + 100.0 * unit(rng), 0.1 + 2.9 * unit(rng)};
    const auto membership = BindCone(cone.r, cone.theta);
    const double radius = 1.0 + 9.0 * unit(rng);
    const double along = cone.r * (1.3 * unit(rng) - 0.1);
    const double side = unit(rng) < 0.5 ? 1.0 : -1.0;
    // A point on the edge ray (upper edge for side = 1), pushed along the edge's outward
    // normal by about the radius, so the disc just touches or just misses the edge.
    const double ex = std::cos(cone.theta), ey = side * std::sin(cone.theta);
    const double nx = -std::sin(cone.theta), ny = side * std::cos(cone.theta);
    const double push = radius + offset(rng);
    const SensedObstacle o =
        MakeSensedObstacle(along * ex + push * nx, along * ey + push * ny, radius);
    const BruteForce brute(o.x, o.y, cone);
    const bool shrunk = brute.Intersects(o.radius - kBoundaryMargin);
    if (shrunk != brute.Intersects(o.radius + kBoundaryMargin)) continue;
    ++compared;
    EXPECT_EQ(membership->Weight(o), shrunk ? 1.0 : 0.0)
        << "obstacle (" << o.x << ", " << o.y << ") radius " << o.radius << ", cone r "
        << cone.r << " theta " << cone.theta;
  }
  EXPECT_GT(compared, 280);
}

TEST(ConeObservationSpaceTest, BatchWeightsEqualWeight) {
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> pos(-140.0, 140.0), rad(0.0, 15.0);
  std::vector<SensedObstacle> obstacles;
  for (int i = 0; i < 5000; ++i) obstacles.push_back(MakeSensedObstacle(pos(rng), pos(rng), rad(rng)));
  // Degenerate ones: at the apex, on the axis, exactly touching the range.
  obstacles.push_back(MakeSensedObstacle(0.0, 0.0, 0.0));
  obstacles.push_back(MakeSensedObstacle(0.0, 0.0, 5.0));
  obstacles.push_back(MakeSensedObstacle(60.0, 0.0, 5.0));
  obstacles.push_back(MakeSensedObstacle(-60.0, 0.0, 5.0));
  for (const Cone cone : {Cone{55.0, 0.392}, Cone{99.0, 0.785}, Cone{22.0, 0.523},
                          Cone{70.0, 1.9}, Cone{40.0, kPi}}) {
    const auto membership = BindCone(cone.r, cone.theta);
    std::vector<double> batch(obstacles.size(), -1.0);
    membership->Weights(obstacles, batch);
    for (size_t i = 0; i < obstacles.size(); ++i)
      ASSERT_EQ(batch[i], membership->Weight(obstacles[i]))
          << "obstacle " << i << " (" << obstacles[i].x << ", " << obstacles[i].y
          << ") radius " << obstacles[i].radius << ", cone r " << cone.r << " theta "
          << cone.theta;
  }
}

TEST(ConeObservationSpaceTest, ObstacleStraightAheadAtTheRange) {
  const double r = 55.0, R = 10.0;
  const auto membership = BindCone(r, 0.392);
  EXPECT_EQ(membership->Weight(MakeSensedObstacle(r + R - 0.01, 0.0, R)), 1.0);
  EXPECT_EQ(membership->Weight(MakeSensedObstacle(r + R + 0.01, 0.0, R)), 0.0);
}

TEST(ConeObservationSpaceTest, ObstacleCoveringTheApexIsInsideWhateverItsBearing) {
  const auto membership = BindCone(55.0, 0.392);
  EXPECT_EQ(membership->Weight(MakeSensedObstacle(-3.0, 2.0, 10.0)), 1.0);
  EXPECT_EQ(membership->Weight(MakeSensedObstacle(-9.9, 0.0, 10.0)), 1.0);
  EXPECT_EQ(membership->Weight(MakeSensedObstacle(0.0, -9.0, 10.0)), 1.0);
}

TEST(ConeObservationSpaceTest, ObstacleBehindIsOutsideUnlessTheConeIsFull) {
  const SensedObstacle behind = MakeSensedObstacle(-30.0, 0.0, 10.0);
  EXPECT_EQ(BindCone(55.0, 0.392)->Weight(behind), 0.0);
  EXPECT_EQ(BindCone(55.0, 1.5)->Weight(behind), 0.0);
  // A half-angle of pi is the whole disc of radius r_obs.
  EXPECT_EQ(BindCone(55.0, kPi)->Weight(behind), 1.0);
}

TEST(ConeObservationSpaceTest, ObstacleBesideTheEdgeIsDecidedByItsDistanceToTheEdge) {
  // Edge at 45 degrees; the centre sits 30 along the edge and `gap` off it, outward.
  const double theta = kPi / 4, R = 5.0;
  const auto membership = BindCone(100.0, theta);
  auto beside = [&](double gap) {
    const double along = 30.0;
    return MakeSensedObstacle(along * std::cos(theta) - gap * std::sin(theta),
                              along * std::sin(theta) + gap * std::cos(theta), R);
  };
  EXPECT_EQ(membership->Weight(beside(R - 0.01)), 1.0);
  EXPECT_EQ(membership->Weight(beside(R + 0.01)), 0.0);
}

TEST(ConeObservationSpaceTest, ObstacleBeyondTheTipIsDecidedByItsDistanceToTheTip) {
  // Centre beyond the tip (r e), outward along the edge direction.
  const double theta = 0.5, r = 50.0, R = 4.0;
  const auto membership = BindCone(r, theta);
  const double ex = std::cos(theta), ey = std::sin(theta);
  const double nx = -std::sin(theta), ny = std::cos(theta);
  auto beyond = [&](double gap) {
    // 45 degrees between the edge direction and its outward normal.
    const double dx = (ex + nx) / std::sqrt(2.0), dy = (ey + ny) / std::sqrt(2.0);
    return MakeSensedObstacle(r * ex + gap * dx, r * ey + gap * dy, R);
  };
  EXPECT_EQ(membership->Weight(beyond(R - 0.01)), 1.0);
  EXPECT_EQ(membership->Weight(beyond(R + 0.01)), 0.0);
}

std::string BindError(double r, double theta) {
  try {
    BindCone(r, theta);
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "(no exception)";
}

TEST(ConeObservationSpaceTest, BindRejectsBadRangeNamingIt) {
  EXPECT_THAT(BindError(0.0, 0.5), HasSubstr("r_obs"));
  EXPECT_THAT(BindError(-1.0, 0.5), HasSubstr("r_obs"));
  EXPECT_THAT(BindError(std::nan(""), 0.5), HasSubstr("r_obs"));
  EXPECT_THAT(BindError(std::numeric_limits<double>::infinity(), 0.5), HasSubstr("r_obs"));
}

TEST(ConeObservationSpaceTest, BindRejectsBadHalfAngleNamingIt) {
  EXPECT_THAT(BindError(50.0, 0.0), HasSubstr("theta_obs"));
  EXPECT_THAT(BindError(50.0, -0.2), HasSubstr("theta_obs"));
  EXPECT_THAT(BindError(50.0, std::nextafter(kPi, 4.0)), HasSubstr("theta_obs"));
  EXPECT_THAT(BindError(50.0, std::nan("")), HasSubstr("theta_obs"));
  EXPECT_EQ(BindError(50.0, kPi), "(no exception)");
}

TEST(ConeObservationSpaceTest, MayIntersectIsTrueWheneverSomeConeInTheBoxSeesTheObstacle) {
  const ConeObservationSpace space;
  std::mt19937_64 rng(31);
  std::uniform_real_distribution<double> unit(0.0, 1.0), pos(-140.0, 140.0);
  int positives = 0;
  for (int trial = 0; trial < 20000; ++trial) {
    const double r_lo = 10.0 + 100.0 * unit(rng), r_hi = r_lo + 20.0 * unit(rng);
    const double t_lo = 0.1 + 1.0 * unit(rng), t_hi = t_lo + 0.5 * unit(rng);
    const double lower[2] = {r_lo, t_lo}, upper[2] = {r_hi, t_hi};
    const double r = r_lo + (r_hi - r_lo) * unit(rng), theta = t_lo + (t_hi - t_lo) * unit(rng);
    const SensedObstacle o = MakeSensedObstacle(pos(rng), pos(rng), 10.0);
    if (BindCone(r, theta)->Weight(o) != 1.0) continue;
    ++positives;
    ASSERT_TRUE(space.MayIntersect(o, lower, upper))
        << "obstacle (" << o.x << ", " << o.y << ") seen at r " << r << " theta " << theta
        << " but not at the box corner (" << r_hi << ", " << t_hi << ")";
  }
  EXPECT_GT(positives, 1000);
}

TEST(ConeObservationSpaceTest, MayIntersectIsFalseForObstaclesOutsideTheWidestCone) {
  const ConeObservationSpace space;
  const double lower[2] = {20.0, 0.2}, upper[2] = {50.0, 0.6};
  EXPECT_FALSE(space.MayIntersect(MakeSensedObstacle(70.0, 0.0, 10.0), lower, upper));
  EXPECT_FALSE(space.MayIntersect(MakeSensedObstacle(-30.0, 0.0, 10.0), lower, upper));
  EXPECT_TRUE(space.MayIntersect(MakeSensedObstacle(55.0, 0.0, 10.0), lower, upper));
}

TEST(ConeObservationSpaceTest, NoObstacleBeyondTheReachIsEverInside) {
  const ConeObservationSpace cone;  // Reach: the widest range
  // Discs just beyond the widest range along the axis and at the half-angle: outside;
  // just inside it: inside.
  const double upper[2] = {50.0, 0.6};
  EXPECT_EQ(cone.Reach(upper), 50.0);
  EXPECT_EQ(cone.Bind(upper)->Weight(MakeSensedObstacle(60.01, 0.0, 10.0)), 0.0);
  EXPECT_EQ(cone.Bind(upper)->Weight(MakeSensedObstacle(59.99, 0.0, 10.0)), 1.0);
}

}  // namespace
}  // namespace glimpse
