#include "inference/policy_rollout.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <exception>
#include <limits>
#include <memory>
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

// One roll-out in progress: the states so far and the observation frames its next
// decision sees. Roll-outs advance one decision at a time, so a thread can run several
// side by side and plan for all of them as one batch.
class Rollout {
 public:
  Rollout(const World& world, const DetectionFunction& detection, const DiffusionModel& model,
          double h, int max_steps, uint64_t seed, uint32_t trajectory)
      : world_(world), detection_(detection), model_(model), h_(h), max_steps_(max_steps),
        trajectory_(trajectory), detection_draws_(seed, RandomStream::Purpose::kDetection),
        noise_(seed, RandomStream::Purpose::kPolicy), states_{world.start}, history_(1) {
    history_[0].state = world.start;
    history_[0].goal = world.goal;
    NoticeObstacles(world, detection, detection_draws_, trajectory, 0, 0.0, world.start,
                    history_[0].detected);
  }

  bool done() const { return done_; }
  std::span<const ObservationFrame> history() const { return history_; }
  uint32_t decisions() const { return decision_; }
  std::vector<AgentState>& states() { return states_; }

  // The next decision's standard normals, four per address (trajectory, decision, i).
  void FillNormals(std::span<float> out) const {
    for (size_t i = 0; i < out.size(); i += 4) {
      const auto z = noise_.Normals(trajectory_, decision_, static_cast<uint32_t>(i / 4));
      for (size_t j = 0; j < 4 && i + j < out.size(); ++j)
        out[i + j] = static_cast<float>(z[j]);
    }
  }

  // Carries out the first executed_actions of the plan, sensing after each.
  void Execute(std::span<const float> actions) {
    ++decision_;
    const int keep = model_.observation.observation_steps;
    for (int k = 0; k < model_.policy.executed_actions && !done_; ++k) {
      // A model whose weights or normaliser overflow plans NaN or infinite moves; a
      // roll-out through them has no distance to anything, so it stops here.
      if (!std::isfinite(actions[3 * k]) || !std::isfinite(actions[3 * k + 1]) ||
          !std::isfinite(actions[3 * k + 2]))
        Fail("planned a non-finite action");
      done_ = ExecuteDisplacement(world_, Vec2(actions[3 * k], actions[3 * k + 1]),
                                  actions[3 * k + 2], model_.policy.action_stride,
                                  model_.policy.body_fixed_sensor, max_steps_, t_, states_);
      const AgentState& reached = states_.back();
      if (!std::isfinite(reached.position.x()) || !std::isfinite(reached.position.y()))
        Fail("moved the agent to a non-finite position");
      ObservationFrame frame;
      frame.state = states_.back();
      frame.goal = world_.goal;
      NoticeObstacles(world_, detection_, detection_draws_, trajectory_, t_, t_ * h_,
                      frame.state, frame.detected);
      history_.push_back(std::move(frame));
      if (static_cast<int>(history_.size()) > keep) history_.erase(history_.begin());
    }
  }

 private:
  [[noreturn]] void Fail(const std::string& what) const {
    throw std::runtime_error("the learned policy " + what + " (layout " +
                             std::to_string(trajectory_) + ", decision " +
                             std::to_string(decision_) + ")");
  }

  const World& world_;
  const DetectionFunction& detection_;
  const DiffusionModel& model_;
  double h_;
  int max_steps_;
  uint32_t trajectory_;
  RandomStream detection_draws_, noise_;
  std::vector<AgentState> states_;
  std::vector<ObservationFrame> history_;
  int t_ = 0;
  uint32_t decision_ = 0;
  bool done_ = false;
};

// Plans the next decision of every roll-out in `active` as one batch and carries it out.
void Advance(std::span<Rollout* const> active, DiffusionPolicy& policy,
             std::vector<float>& normals, std::vector<float>& actions) {
  const size_t per = policy.NormalsPerDecision(), n = policy.ActionsSize();
  normals.resize(active.size() * per);
  actions.resize(active.size() * n);
  std::vector<std::span<const ObservationFrame>> histories;
  for (size_t i = 0; i < active.size(); ++i) {
    active[i]->FillNormals(std::span(normals).subspan(i * per, per));
    histories.push_back(active[i]->history());
  }
  policy.PlanBatch(histories, normals, actions);
  for (size_t i = 0; i < active.size(); ++i)
    active[i]->Execute(std::span(actions).subspan(i * n, n));
}

}  // namespace

bool ExecuteDisplacement(const World& world, const Vec2& d, double dpsi, int stride,
                         bool body_fixed_sensor, int max_steps, int& t,
                         std::vector<AgentState>& states) {
  const AgentState from = states.back();
  for (int j = 1; j <= stride; ++j) {
    AgentState x = from;
    x.position = from.position + d * (static_cast<double>(j) / stride);
    x.psi = WrapAngle(from.psi + dpsi * j / stride);
    if (body_fixed_sensor) x.phi = x.psi;
    else if (d.norm() > 1e-12) x.phi = std::atan2(d.y(), d.x());
    states.push_back(x);
    ++t;
    if (world.GoalReached(x.position) || t >= max_steps) return true;
  }
  return false;
}

std::vector<AgentState> RolloutTrajectory(const World& world, const DetectionFunction& detection,
                                          DiffusionPolicy& policy, double h, int max_steps,
                                          uint64_t seed, uint32_t trajectory,
                                          size_t* decisions) {
  Rollout rollout(world, detection, policy.model(), h, max_steps, seed, trajectory);
  std::vector<float> normals, actions;
  Rollout* const active[] = {&rollout};
  while (!rollout.done()) Advance(active, policy, normals, actions);
  if (decisions) *decisions += rollout.decisions();
  return std::move(rollout.states());
}

TrajectoryMetrics MeasureTrajectory(const World& world, std::span<const AgentState> states,
                                    double h, const RolloutOptions& options) {
  TrajectoryMetrics m;
  if (states.empty()) return m;
  m.reached_goal = world.GoalReached(states.back().position);
  size_t near = 0;
  const Box& box = world.bounds;
  for (size_t t = 0; t < states.size(); ++t) {
    const Vec2& p = states[t].position;
    if ((p.array() < box.min.array()).any() || (p.array() > box.max.array()).any())
      m.left_world = true;
    bool close = false;
    for (const Obstacle& o : world.obstacles) {
      const double d = (p - o.CentreAt(t * h)).norm();
      if (d < o.radius() + options.agent_radius) {
        m.collided = true;
        if (t == 0) m.started_in_obstacle = true;
      }
      if (d < options.proximity_radius) close = true;
    }
    near += close;
  }
  m.proximity_rate = static_cast<double>(near) / static_cast<double>(states.size());
  return m;
}

PolicyComparison CompareWithReference(const Scenario& scenario, const DiffusionPolicy& policy,
                                      const RolloutOptions& options) {
  if (options.trajectories < 1)
    throw std::invalid_argument("trajectories = " + std::to_string(options.trajectories) +
                                "; must be >= 1");
  if (options.batch < 1)
    throw std::invalid_argument("batch = " + std::to_string(options.batch) + "; must be >= 1");
  const AgentModel reference = PaperAgentModel();
  const std::vector<double> params = ParametersFromMap(reference, scenario.truth);
  const auto detection = reference.observation->Bind(params);
  const TrajectorySpec spec{scenario.h, scenario.max_steps, scenario.noise};
  const size_t n = static_cast<size_t>(options.trajectories);
  // Compared without the sum, which wraps around for a first_layout near 2^64.
  if (options.first_layout > std::numeric_limits<uint32_t>::max() ||
      n - 1 > std::numeric_limits<uint32_t>::max() - options.first_layout)
    throw std::invalid_argument("first_layout + trajectories passes the last layout index");
  // Result i is layout first_layout + i, with that layout's draws.
  auto layout = [&](size_t i) { return static_cast<uint32_t>(options.first_layout + i); };

  PolicyComparison out;
  std::vector<TrajectoryMetrics>& learned = out.learned_metrics;
  std::vector<TrajectoryMetrics>& ref = out.reference_metrics;
  learned.resize(n);
  ref.resize(n);
  out.frechet.resize(n);
  out.frechet_floor_at_goal.resize(n);
  if (options.keep_trajectories) out.learned_trajectories.resize(n);
  std::atomic<size_t> done{0}, decisions{0}, next{0};
  std::mutex mutex;  // progress and errors
  std::exception_ptr error;
  size_t error_index = std::numeric_limits<size_t>::max();
  std::atomic<bool> failed{false};
  const auto started = std::chrono::steady_clock::now();
  auto finish = [&](size_t i, const World& world, const std::vector<AgentState>& a) {
    const std::vector<AgentState> b =
        SimulateTrajectory(world, reference, params, spec, options.seed, layout(i));
    std::vector<Vec2> pa, pb;
    for (const AgentState& x : a) pa.push_back(x.position);
    for (const AgentState& x : b) pb.push_back(x.position);
    out.frechet[i] = NormalizedFrechet(pa, pb, world.start.position, world.goal);
    const double short_by = (pb.back() - world.goal).norm() - world.goal_tolerance;
    out.frechet_floor_at_goal[i] =
        std::max(0.0, short_by) * 100.0 / (world.goal - world.start.position).norm();
    learned[i] = MeasureTrajectory(world, a, scenario.h, options);
    ref[i] = MeasureTrajectory(world, b, scenario.h, options);
    if (options.keep_trajectories) out.learned_trajectories[i] = Trajectory{world, a};
    const size_t finished = ++done;
    if (options.progress) {
      std::lock_guard<std::mutex> lock(mutex);
      options.progress(finished, n);
    }
  };
  // Each thread keeps up to options.batch roll-outs going and plans for them as one
  // batch, taking the next layout whenever one ends. Which thread runs a layout, and
  // beside which others, changes no bit of it.
  const int threads = internal::ResolveThreads(options.threads);
  // No thread takes more than its share, so a few layouts still spread over threads.
  const size_t batch =
      std::min<size_t>(static_cast<size_t>(options.batch), (n + threads - 1) / threads);
#pragma omp parallel num_threads(threads) if (threads > 1 && n > 1)
  {
    struct Slot {
      size_t index;
      std::unique_ptr<World> world;
      std::unique_ptr<Rollout> rollout;
    };
    std::vector<Slot> slots;
    try {
      DiffusionPolicy worker(policy);  // its own scratch buffers; the copy is cheap
      std::vector<float> normals, actions;
      std::vector<Rollout*> active;
      while (!failed) {
        while (slots.size() < batch) {
          const size_t i = next++;
          if (i >= n) break;
          auto world = std::make_unique<World>(DrawLayout(scenario, options.seed, layout(i)));
          auto rollout = std::make_unique<Rollout>(*world, *detection, policy.model(),
                                                   scenario.h, scenario.max_steps,
                                                   options.seed, layout(i));
          slots.push_back({i, std::move(world), std::move(rollout)});
        }
        if (slots.empty()) break;
        active.clear();
        for (const Slot& slot : slots) active.push_back(slot.rollout.get());
        Advance(active, worker, normals, actions);
        for (size_t k = 0; k < slots.size();) {
          if (!slots[k].rollout->done()) {
            ++k;
            continue;
          }
          decisions += slots[k].rollout->decisions();
          finish(slots[k].index, *slots[k].world, slots[k].rollout->states());
          slots.erase(slots.begin() + static_cast<std::ptrdiff_t>(k));
        }
      }
    } catch (...) {
      std::lock_guard<std::mutex> lock(mutex);
      size_t first = std::numeric_limits<size_t>::max();
      for (const Slot& slot : slots) first = std::min(first, slot.index);
      if (first <= error_index) {
        error_index = first;
        error = std::current_exception();
      }
      failed = true;
    }
  }
  if (error) std::rethrow_exception(error);
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  out.decisions_per_second = static_cast<double>(decisions) / seconds;

  auto summarise = [&](const std::vector<TrajectoryMetrics>& m) {
    RolloutSummary s;
    for (const TrajectoryMetrics& x : m) {
      s.goal_rate += x.reached_goal;
      s.collision_rate += x.collided;
      s.proximity_rate += x.proximity_rate;
      s.left_world_rate += x.left_world;
    }
    s.goal_rate /= n;
    s.collision_rate /= n;
    s.proximity_rate /= n;
    s.left_world_rate /= n;
    return s;
  };
  out.learned = summarise(learned);
  out.reference = summarise(ref);
  std::tie(out.frechet_mean, out.frechet_std) = MeanAndStd(out.frechet);
  out.frechet_floor_at_goal_mean = MeanAndStd(out.frechet_floor_at_goal).first;
  std::tie(out.frechet_mean_reference_reached, out.frechet_std_reference_reached) =
      MeanAndStd(out.frechet, [&](size_t i) { return ref[i].reached_goal; });
  std::tie(out.frechet_mean_start_clear, out.frechet_std_start_clear) =
      MeanAndStd(out.frechet, [&](size_t i) { return !ref[i].started_in_obstacle; });
  return out;
}

}  // namespace glimpse
