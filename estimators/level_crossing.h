// Where a continuous function of one variable crosses a level, given a bracket.
//
// The profile-likelihood intervals (uncertainty.h, full_profile.h) end where a smooth
// log-likelihood falls through the cut. Boost's TOMS 748 (Alefeld, Potra and Shi)
// finds that crossing in a handful of evaluations where bisection needs forty, and
// keeps bisection's guarantee that the bracket shrinks.
#pragma once

#include <functional>

namespace glimpse {

// The end of a bracket around the crossing of `level` by f that lies on the inside
// (f(inside) >= level > f(outside)), once the bracket is at most `resolution` wide:
// a point where f is still at or above the level. `f_inside`, `f_outside` are f at the
// bracket's ends (already known to the caller). Counts evaluations into *evaluations
// when given.
double LevelCrossing(const std::function<double(double)>& f, double level, double inside,
                     double f_inside, double outside, double f_outside, double resolution,
                     int* evaluations = nullptr);

}  // namespace glimpse
