// Discrete Frechet distance between two polylines (Eiter and Mannila 1994).
//
//   F(a, b) = min over monotone couplings of the max distance between coupled points,
//
// computed by the usual dynamic programme one row at a time (O(|a| |b|) time, O(|b|)
// memory), on squared distances so that no square root is taken inside the loop.
// NormalizedFrechet is the paper's figure: 100 F / |goal - start|.
//
//   double f = DiscreteFrechet(a, b);
#pragma once

#include <span>

#include "models/geometry.h"

namespace glimpse {

// Throws std::invalid_argument if either curve is empty.
double DiscreteFrechet(std::span<const Vec2> a, std::span<const Vec2> b);

double NormalizedFrechet(std::span<const Vec2> a, std::span<const Vec2> b,
                         const Vec2& start, const Vec2& goal);

}  // namespace glimpse
