// Coordinate-wise exact maximisation on the hard-cone likelihood.
//
// Each sweep visits the estimated parameters in turn. A parameter with a membership
// threshold (r_obs, theta_obs of the cone) is set to the midpoint of the best piece of
// its exact profile (inference/profile_likelihood.h) with the others held; any other
// parameter (p_obs, on which the likelihood is smooth) is maximised by Brent's line
// search. Brent's maximum is local: where it lies below the sweep's start (two modes
// in p_obs), the line searches' moves are undone and the threshold moves kept, so no
// sweep ever lowers the value. After each sweep Hooke-Jeeves pattern moves repeat the
// sweep's displacement, doubling it while that pays; when a sweep moves or gains
// nothing, diagonal probes (every sign combination at 1e-3 .. 1e-6 of the widths) look
// for the ridge that couples r_obs and theta_obs, and sweeping resumes from any
// improvement.
// Otherwise it stops. It finds the exact maximiser along each axis, so it is the
// natural last stage of a chain (cem+profile): a global method brings it near, the
// sweep makes it exact.
#pragma once

#include "estimators/estimator.h"

namespace glimpse {

class ProfileEstimator final : public Estimator {
 public:
  struct Options {
    int max_sweeps = 20;
    double tolerance = 1e-9;          // of the bound width
    double line_search_tolerance = 1e-7;  // of the bound width, Brent on smooth parameters
    // The diagonal probes after a sweep that moved nothing (see above); off where no
    // two threshold parameters are estimated together and nothing couples them.
    bool diagonal_probes = true;
    // Half-width, as a fraction of the bounds, of the range each exact profile sweeps
    // around the current value, doubled while the best piece reaches the range's edge;
    // 1 (the default) sweeps the whole box, which finds the best piece along each axis
    // globally. A sweep costs one update per crossing in its range, so a local finish
    // (the Ceres chain's) sweeps a window.
    double threshold_window = 1.0;
    bool IsValid(std::string* why) const;
  };

  ProfileEstimator() = default;
  explicit ProfileEstimator(const Options& options) : options_(options) {}

  std::string name() const override { return "profile"; }
  bool uses_gradient() const override { return false; }
  bool tolerates_noise() const override { return false; }
  bool needs_likelihood() const override { return true; }

 private:
  EstimateResult DoEstimate(const EstimationProblem& problem,
                            const EstimatorOptions& options) const override;
  Options options_;
};

// The problem of maximising `engine`'s exact log-likelihood over `estimated` inside
// [lower, upper] from `start` (full vectors), with the model's parameter names: what
// the full profiles and the uncertainty's restarts hand to a ProfileEstimator.
EstimationProblem LikelihoodProblem(const TrajectoryLikelihood& engine,
                                    std::vector<int> estimated, std::vector<double> lower,
                                    std::vector<double> upper, std::vector<double> start);

// Brent's method (golden section with parabolic steps) for the maximum of f on
// [lo, hi], to `tolerance` (absolute) for a unimodal f; counts evaluations into
// *evaluations. On a smooth maximum it needs a few evaluations per digit where golden
// section alone needs five (the p_obs line searches of the sweeps).
double BrentMaximum(const std::function<double(double)>& f, double lo, double hi,
                    double tolerance, int* evaluations);

}  // namespace glimpse
