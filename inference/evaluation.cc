#include "inference/evaluation.h"

#include <atomic>
#include <cmath>
#include <mutex>
#include <stdexcept>
#include <string>
#include <tuple>

#include "inference/frechet_distance.h"
#include "inference/mean_and_std.h"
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
    if (!std::isfinite(result.per_trajectory[i]))
      throw std::invalid_argument("evaluate: trajectory " + std::to_string(i) +
                                  ": its distance to the regenerated one overflows");
    const size_t n = ++done;
    if (options.progress && (n % 25 == 0 || n == data.trajectories.size())) {
      std::lock_guard<std::mutex> lock(progress_mutex);
      options.progress(n, data.trajectories.size());
    }
  });
  std::tie(result.mean, result.std) = MeanAndStd(result.per_trajectory);
  return result;
}

}  // namespace glimpse
