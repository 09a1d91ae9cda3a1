// Everything about a dataset that does not depend on the observation parameters,
// computed once (the engine's precomputation).
//
// For each step t of each trajectory: the recovered action u_t; the candidates, i.e.
// the obstacles the observation model may detect for some parameter vector in the
// search box (ObservationModel::MayDetect), expressed in the sensor frame; and, when
// there are at most K candidates, the table log pi(u_t | x_t, z) over all 2^n subsets
// z of the candidates (bit i of the index = candidate i detected). Steps without
// candidates contribute log pi(u_t | x_t, {}) whatever the parameters; their sum is
// stored once per trajectory. The policy is deterministic, so this table is exact and
// is shared by every evaluation.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "inference/subset_marginal.h"  // kRelevantWindow
#include "models/agent_model.h"
#include "models/dataset.h"

namespace glimpse::internal {

// 24 bytes: an evaluation streams every cached step, so size is speed. Candidate, table
// and relevant-subset offsets are running sums within a trajectory, not stored.
//
// Relevant subsets: with a sharp action noise almost every subset's log pi is hundreds
// below the best (the action it predicts is not the one taken). A tabled step lists
// the subsets within kRelevantWindow of its best, best first; the marginal sums over
// those alone whenever that sum provably dominates everything left out (each unlisted
// term is below max weight x e^relevant_floor; see SparseLogMarginal) to double
// precision; otherwise the engine enumerates all subsets.
struct CachedStep {
  double log_policy_empty = 0.0;  // log pi(u | x, {}): the term when nothing is detectable
  double relevant_floor = 0.0;    // best log pi of the step minus kRelevantWindow
  uint32_t step = 0;
  uint16_t num_candidates = 0;
  uint16_t num_relevant = 0;  // > 0: tabled (log_policy holds 2^n entries); 0: live
  bool tabled() const { return num_relevant > 0; }
};

// A step's detection outcomes are 64-bit masks (bit i = candidate i detected) in the
// tables, the Monte Carlo draws, the exact profile and LiveLogPolicy, so a step may
// have at most this many candidates; BuildStepCache refuses more, naming the step.
inline constexpr size_t kMaxStepCandidates = 64;

struct StepCache {
  std::vector<CachedStep> steps;        // steps with candidates, grouped by trajectory
  std::vector<size_t> trajectory_begin;  // trajectory i owns steps[begin[i], begin[i+1])
  std::vector<uint64_t> trajectory_candidates;  // first candidate of each trajectory
  std::vector<uint64_t> trajectory_tables;      // first table entry of each trajectory
  std::vector<double> constant;          // per trajectory: sum over steps w/o candidates
  std::vector<size_t> num_steps;         // per trajectory: number of actions
  std::vector<SensedObstacle> candidates;
  std::vector<uint32_t> candidate_ids;   // index of the obstacle in its world
  std::vector<uint64_t> trajectory_relevant;    // first relevant subset of each trajectory
  std::vector<double> log_policy;        // tables, 2^n entries per tabled step
  std::vector<uint16_t> relevant;        // relevant subsets of tabled steps, best first
  int max_candidates = 0;
  size_t live_steps = 0;                 // steps with more than K candidates

  size_t memory_bytes() const;
};

struct StepCacheOptions {
  int max_table_candidates = 12;  // K: tables up to 2^K entries per step (K <= 15)
  int threads = 0;
};

// Throws std::invalid_argument naming the trajectory and step on a non-finite state or
// recovered action, or on more than kMaxStepCandidates candidates; on a scoring noise
// that is not a proper density, or when the dataset's recorded dynamics are not the
// model's.
StepCache BuildStepCache(const Dataset& data, const AgentModel& model,
                         const ActionNoise& scoring, std::span<const double> lower,
                         std::span<const double> upper, const StepCacheOptions& options);

// The cache for a box inside the one `cache` was built for: candidates that cannot be
// detected anywhere in [lower, upper] are dropped and their tables sliced to the
// subsets without them; steps left without candidates, and steps whose candidates are
// all detected with one fixed p_obs everywhere in the box
// (ObservationModel::ConstantProbability), join the trajectory's constant.
// Inside the smaller box an evaluation agrees with `cache` to rounding (the constant
// is summed in another order), and is as deterministic. `monte_carlo`: the engine
// scores every step with a candidate by Monte Carlo (force_monte_carlo), so the steps
// of fixed probability are kept as they are (their exact term is not the engine's).
StepCache RestrictStepCache(const StepCache& cache, const AgentModel& model,
                            std::span<const double> lower, std::span<const double> upper,
                            bool monte_carlo = false);

// log pi(u_t | x_t, z) for z = the candidates of `step` whose bit is set in `mask`,
// computed live (for steps without a table).
double LiveLogPolicy(const Dataset& data, const AgentModel& model, const ActionNoise& scoring,
                     size_t trajectory, uint32_t step,
                     std::span<const uint32_t> candidate_ids, uint64_t mask);

}  // namespace glimpse::internal
