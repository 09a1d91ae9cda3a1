#include "inference/demonstrations.h"

#include <algorithm>
#include <numeric>
#include <stdexcept>
#include <string>

#include "inference/parallel.h"
#include "inference/random_stream.h"
#include "inference/simulator.h"

namespace glimpse {

Demonstrations BuildDemonstrations(const Dataset& data, const AgentModel& model,
                                   const DemonstrationOptions& options,
                                   std::span<const uint32_t> ids) {
  std::string why;
  if (!options.observation.IsValid(&why)) throw std::invalid_argument(why);
  if (options.action_stride < 1 || options.horizon < 1 || options.frame_step < 1)
    throw std::invalid_argument("action_stride, horizon and frame_step must be >= 1");
  const std::vector<double> params = ParametersFromMap(model, data.info.truth);
  const auto detection = model.observation->Bind(params);
  const RandomStream draws(data.info.seed, RandomStream::Purpose::kDetection);
  const ObservationEncoderConfig& enc = options.observation;
  const int f = enc.frame_dim(), n = enc.observation_steps, s = options.action_stride;
  const int h = options.horizon;
  if (options.expert_labels &&
      (data.info.policy != model.policy->name() || data.info.dynamics != model.dynamics->name()))
    throw std::invalid_argument("expert labels come from the " + model.policy->name() +
                                " policy, but the dataset's policy is '" + data.info.policy +
                                "' and its dynamics '" + data.info.dynamics + "'");
  const TrajectorySpec noise_free{data.info.h, 0, ActionNoise{}};

  // Each trajectory's samples are built independently, then concatenated in id order.
  std::vector<Demonstrations> parts(ids.size());
  internal::ParallelFor(ids.size(), 0, [&](size_t j) {
    const uint32_t id = ids[j];
    if (id >= data.trajectories.size())
      throw std::invalid_argument("trajectory " + std::to_string(id) + " is not in the dataset");
    const Trajectory& tr = data.trajectories[id];
    const int steps = static_cast<int>(tr.states.size()) - 1;
    if (steps < 1) return;
    // What was noticed at each step, drawn once; encoded per sample, since in the
    // agent frame a frame's encoding depends on the decision it conditions.
    std::vector<ObservationFrame> frames(steps);
    for (int t = 0; t < steps; ++t) {
      frames[t].state = tr.states[t];
      frames[t].goal = tr.world.goal;
      NoticeObstacles(tr.world, *detection, draws, id, t, t * data.info.h, frames[t].state,
                      frames[t].detected);
    }
    Demonstrations& part = parts[j];
    for (int t = 0; t < steps; t += options.frame_step) {
      const AgentState& now = tr.states[t];
      for (int k = 0; k < n; ++k) {
        const int at = std::max(t - s * (n - 1 - k), 0);
        part.conditions.resize(part.conditions.size() + f);
        EncodeFrame(frames[at], now, enc,
                    std::span<float>(part.conditions).subspan(part.conditions.size() - f));
      }
      const size_t first = part.actions.size();
      // The states the labels are read from, and the index of `now` among them.
      std::span<const AgentState> after(tr.states);
      int start = t;
      std::vector<AgentState> continued;
      if (options.expert_labels) {
        continued = ContinueTrajectory(tr.world, model, *detection, noise_free, data.info.seed,
                                       id, now, t, std::min(h * s, data.info.max_steps - t));
        after = continued;
        start = 0;
      }
      const int last = static_cast<int>(after.size()) - 1;
      for (int k = 0; k < h; ++k) {
        const AgentState& from = after[std::min(start + k * s, last)];
        const AgentState& to = after[std::min(start + (k + 1) * s, last)];
        part.actions.push_back(static_cast<float>(to.position.x() - from.position.x()));
        part.actions.push_back(static_cast<float>(to.position.y() - from.position.y()));
        part.actions.push_back(static_cast<float>(WrapAngle(to.psi - from.psi)));
      }
      ActionsToPolicyFrame(enc, now, tr.world.goal, std::span<float>(part.actions).subspan(first));
      part.trajectory.push_back(id);
    }
  });

  Demonstrations out;
  out.cond_dim = enc.cond_dim();
  out.horizon = h;
  for (const Demonstrations& part : parts) {
    out.conditions.insert(out.conditions.end(), part.conditions.begin(), part.conditions.end());
    out.actions.insert(out.actions.end(), part.actions.begin(), part.actions.end());
    out.trajectory.insert(out.trajectory.end(), part.trajectory.begin(), part.trajectory.end());
  }
  if (out.size() == 0)
    throw std::invalid_argument("the dataset has no recorded steps to learn from");
  return out;
}

std::vector<uint32_t> GoalReachingTrajectories(const Dataset& data,
                                               std::span<const uint32_t> ids) {
  std::vector<uint32_t> out;
  for (const uint32_t id : ids) {
    if (id >= data.trajectories.size())
      throw std::invalid_argument("trajectory " + std::to_string(id) + " is not in the dataset");
    const Trajectory& tr = data.trajectories[id];
    if (!tr.states.empty() && tr.world.GoalReached(tr.states.back().position)) out.push_back(id);
  }
  return out;
}

void SplitTrajectories(size_t count, double validation_fraction, uint64_t seed,
                       std::vector<uint32_t>& training, std::vector<uint32_t>& validation) {
  if (!(validation_fraction >= 0.0 && validation_fraction < 1.0))
    throw std::invalid_argument("validation_fraction = " + std::to_string(validation_fraction) +
                                "; must be in [0, 1)");
  std::vector<uint32_t> order(count);
  std::iota(order.begin(), order.end(), 0u);
  // Sort by an addressed uniform: a seeded shuffle that needs no sequential generator.
  const RandomStream stream(seed, RandomStream::Purpose::kEstimator);
  std::vector<double> key(count);
  for (size_t i = 0; i < count; ++i) key[i] = stream.Uniform(static_cast<uint32_t>(i), 0, 7);
  std::sort(order.begin(), order.end(), [&](uint32_t x, uint32_t y) { return key[x] < key[y]; });
  size_t held = static_cast<size_t>(validation_fraction * static_cast<double>(count) + 0.5);
  // At least one of each where there are two; a single trajectory is kept for training.
  if (validation_fraction > 0.0) held = count >= 2 ? std::clamp<size_t>(held, 1, count - 1) : 0;
  validation.assign(order.begin(), order.begin() + held);
  training.assign(order.begin() + held, order.end());
  std::sort(validation.begin(), validation.end());
  std::sort(training.begin(), training.end());
}

}  // namespace glimpse
