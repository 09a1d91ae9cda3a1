// Expected improvement in log form, the acquisition of Bayesian optimisation
// (bayesian_optimization.h): for f ~ N(mean, sd^2) and the best value so far
// (the incumbent), EI = E[max(f - incumbent, 0)] = sd (z Phi(z) + phi(z)) with
// z = (mean - incumbent) / sd. Far below the incumbent EI underflows long before
// its logarithm does, and the argmax of log EI is what an optimiser of the
// acquisition needs.
//
//   double a = internal::LogExpectedImprovement(mean, sd, best);  // natural log
#pragma once

namespace glimpse::internal {

// log(z Phi(z) + phi(z)) for every finite z, without underflow or cancellation:
// directly for z > -1, by the scaled complementary error function for -25 <= z <= -1,
// and by the asymptotic series 1 - |z| Phi(z) / phi(z) = sum_k (-1)^(k+1) (2k-1)!! /
// z^(2k) below (Ament et al. 2023, "Unexpected improvements to expected improvement").
double LogExpectedImprovementFactor(double z);

// log E[max(f - incumbent, 0)] for f ~ N(mean, sd^2): log sd + the factor at
// z = (mean - incumbent) / sd; log(max(mean - incumbent, 0)) when sd = 0.
double LogExpectedImprovement(double mean, double sd, double incumbent);

}  // namespace glimpse::internal
