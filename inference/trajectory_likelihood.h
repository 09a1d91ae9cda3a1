// The trajectory likelihood engine.
//
//   log p(D; theta) = sum_tau sum_t log sum_z O(z | x_t; theta) pi(u_t | x_t, z)
//
// natural log, higher is better. theta is the observation model's parameter vector
// (its space's parameters, then p_obs); u_t is recovered from x_t and x_{t+1} through
// the dynamics; O is the independent-detection factor over the obstacles the model can
// see; pi is the policy's mean action scored by the action noise.
//
// What is computed once (constructor): the candidates of every step for the search box
// and the policy's log-density for every detection subset (step_cache.h). What one
// Evaluate costs: one detection probability per candidate and one small subset sum per
// step that has candidates. The marginal is exact (enumeration) where at most K
// candidates can be detected, and Monte Carlo with M draws beyond K or when
// force_monte_carlo is set; LikelihoodResult says which it used, and how often.
// Evaluate is parallel over trajectories with a fixed reduction order: the same
// inputs give the same bits on any thread count.
//
//   TrajectoryLikelihood engine(data, PaperAgentModel(), lower, upper, {});
//   LikelihoodResult r = engine.Evaluate(std::vector<double>{55, 0.392, 0.75});
//   std::cout << r.log_likelihood << " +/- " << r.standard_error;
#pragma once

#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "inference/step_cache.h"
#include "models/agent_model.h"
#include "models/dataset.h"

namespace glimpse {

struct LikelihoodOptions {
  int max_exact_candidates = 12;   // K in [0, 15]: enumerate up to 2^K subsets per step
  int monte_carlo_draws = 256;     // M: draws per step when not exact
  bool force_monte_carlo = false;  // Monte Carlo on every step with a candidate
  uint64_t seed = 0;               // addresses the Monte Carlo draws
  int threads = 0;                 // 0: all hardware threads
  // Scoring noise; unset (noise-free: every sigma 0 and no lapse) means: the
  // dataset's noise, with DefaultScoringNoise()'s sigma for every entry the dataset left
  // at 0. A lapse with a sigma at 0 is set, and refused (scoring needs every sigma > 0).
  ActionNoise scoring_noise;

  bool IsValid(std::string* why) const;
};

struct LikelihoodResult {
  double log_likelihood = 0.0;
  double standard_error = 0.0;  // of the Monte Carlo part; 0 when exact
  std::vector<double> per_trajectory;
  std::vector<double> per_trajectory_variance;
  size_t exact_steps = 0;        // steps with candidates marginalised exactly
  size_t monte_carlo_steps = 0;  // steps marginalised by Monte Carlo
  size_t constant_steps = 0;     // steps whose term does not depend on theta
  size_t non_finite_steps = 0;   // steps whose term is -inf or NaN
  std::string method() const;    // "exact enumeration", "monte carlo" or "mixed ..."
};

class TrajectoryLikelihood {
 public:
  // `lower` and `upper` bound every parameter the engine will be asked about (one entry
  // per model parameter; a fixed parameter has lower == upper). Throws
  // std::invalid_argument on an empty dataset, bad options, bad data, or a box whose
  // corners the model is not defined at (its Bind: p_obs outside [0, 1], say).
  TrajectoryLikelihood(std::shared_ptr<const Dataset> data, AgentModel model,
                       std::vector<double> lower, std::vector<double> upper,
                       LikelihoodOptions options);

  // Throws std::invalid_argument if params is outside the model's valid range or the
  // box given at construction.
  LikelihoodResult Evaluate(std::span<const double> params) const;

  // Throws std::invalid_argument, naming the parameter, unless params has one entry
  // per model parameter, each inside the box: outside it the cache lacks candidates a
  // larger space would see, so no evaluation there would be right.
  void RequireInBox(std::span<const double> params) const;

  // An engine for a smaller box [lower, upper] inside this one, derived from this
  // engine's cache without touching the dataset again (step_cache.h). Evaluations
  // inside the smaller box agree to rounding, faster: fewer candidates survive. Under
  // force_monte_carlo the standard error and the Monte Carlo steps agree too.
  TrajectoryLikelihood Restricted(std::vector<double> lower, std::vector<double> upper) const;

  const std::vector<double>& lower() const { return lower_; }
  const std::vector<double>& upper() const { return upper_; }
  const AgentModel& model() const { return model_; }
  const Dataset& data() const { return *data_; }
  const ActionNoise& scoring_noise() const { return scoring_; }
  const internal::StepCache& cache() const { return cache_; }
  const LikelihoodOptions& options() const { return options_; }

 private:
  TrajectoryLikelihood() = default;
  std::shared_ptr<const Dataset> data_;
  AgentModel model_;
  std::vector<double> lower_, upper_;
  LikelihoodOptions options_;
  ActionNoise scoring_;
  internal::StepCache cache_;
};

// The scoring noise the engine uses for `data` when the options leave it unset.
ActionNoise ResolveScoringNoise(const Dataset& data, const ActionNoise& requested);

}  // namespace glimpse
