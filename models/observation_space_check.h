// A check of a user's ObservationSpace against the promises the engine relies on
// (observation_space.h), by sampling obstacles around the sensor and parameter boxes
// inside the space's default bounds. Run it on a new model before trusting an
// estimate: a MayIntersect that is not conservative, for instance, silently drops
// candidates from the likelihood.
//
//   const auto problems = glimpse::CheckObservationSpace(MySpace());
//   for (const auto& p : problems) std::fprintf(stderr, "%s\n", p.c_str());
//
// Each broken promise is reported once, with a witness (obstacle, box or parameters);
// an empty list means no sample contradicted any of them.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "models/observation_space.h"

namespace glimpse {

struct ObservationSpaceCheckOptions {
  int boxes = 300;         // random sub-boxes of the default bounds
  int points_per_box = 6;  // parameter vectors sampled inside each box
  int obstacles = 100;     // discs per box, centres uniform in a disc around the sensor
  double extent = 0.0;     // radius of that disc; 0: 1.3 x the default box's Reach
                           // plus the disc radius, or 200 when the Reach is infinite
  double radius = 10.0;    // of the discs
  uint64_t seed = 1;
};

// Throws std::invalid_argument on options out of range. What is checked, with every
// box inside the default bounds:
//   parameters()   at least one; names non-empty, distinct and not "p_obs" (the
//                  detection factor's); finite default bounds with lower < upper;
//   Bind           accepts every point of the box; weights are finite and in [0, 1];
//                  Weights (batch) equals Weight;
//   MayIntersect   true whenever some sampled point of the box gives weight > 0;
//   Reach          weight > 0 only for discs with distance - radius <= Reach(upper);
//   AlwaysInside   when true, the weight is 1 at every sampled point of the box;
//   MembershipThreshold, when given for a parameter: the weight is 1 at values at or
//                  above it and 0 below (the others held at the sampled point).
std::vector<std::string> CheckObservationSpace(
    const ObservationSpace& space, const ObservationSpaceCheckOptions& options = {});

}  // namespace glimpse
