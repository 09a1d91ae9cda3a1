#include "inference/evaluation.h"

#include <atomic>
#include <cmath>
#include <mutex>
#include <stdexcept>

#include "inference/frechet_distance.h"
#include "inference/parallel.h"
#include "inference/random_stream.h"
#include "inference/simulator.h"

namespace glimpse {
namespace {

// Mixed into the seed so the regeneration's draws are keyed apart from any
// simulation's: with the seed itself, a seed equal to the dataset's replayed its
// detections exactly and reported a distance of 0 at the truth.
constexpr uint64_t kRegenerationTag = 0x5245'4745'4e45'5241ull;

std::vector<Vec2> Positions(const std::vector<AgentState>& states) {
  std::vector<Vec2> p;
  p.reserve(states.size());
  for (const AgentState& s : states) p.push_back(s.position);
  return p;
}

}  // namespace

EvaluationResult EvaluateEstimate(const Dataset& data, const AgentModel& model,
                                  std::span<const double> params,
                                  const EvaluationOptions& options) {
  if (data.trajectories.empty()) throw std::invalid_argument("evaluate: empty dataset");
  model.observation->Bind(params);  // validates
  const TrajectorySpec spec{data.info.h, data.info.max_steps, data.info.noise};
  const uint64_t seed = RandomStream::Mix(options.seed ^ kRegenerationTag);
  EvaluationResult result;
  result.per_trajectory.resize(data.trajectories.size());
  std::atomic<size_t> done{0};
  std::mutex progress_mutex;
  internal::ParallelFor(data.trajectories.size(), options.threads, [&](size_t i) {
    const Trajectory& original = data.trajectories[i];
    const auto regenerated = SimulateTrajectory(original.world, model, params, spec, seed,
                                                static_cast<uint32_t>(i));
    result.per_trajectory[i] =
        NormalizedFrechet(Positions(original.states), Positions(regenerated),
                          original.world.start.position, original.world.goal);
    const size_t n = ++done;
    if (options.progress && (n % 25 == 0 || n == data.trajectories.size())) {
      std::lock_guard<std::mutex> lock(progress_mutex);
      options.progress(n, data.trajectories.size());
    }
  });
  double sum = 0.0;
  for (double f : result.per_trajectory) sum += f;
  result.mean = sum / result.per_trajectory.size();
  double ss = 0.0;
  for (double f : result.per_trajectory) ss += (f - result.mean) * (f - result.mean);
  result.std = std::sqrt(ss / result.per_trajectory.size());
  return result;
}

}  // namespace glimpse
