#include "inference/policy_rollout.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <mutex>
#include <stdexcept>
#include <tuple>

#include "inference/frechet_distance.h"
#include "inference/mean_and_std.h"
#include "inference/parallel.h"
#include "inference/random_stream.h"
#include "inference/simulator.h"

namespace glimpse {
namespace {

// The decision's standard normals, four per address.
void FillNormals(const RandomStream& stream, uint32_t trajectory, uint32_t decision,
                 std::span<float> out) {
  for (size_t i = 0; i < out.size(); i += 4) {
    const auto z = stream.Normals(trajectory, decision, static_cast<uint32_t>(i / 4));
    for (size_t j = 0; j < 4 && i + j < out.size(); ++j) out[i + j] = static_cast<float>(z[j]);
  }
}

}  // namespace

std::vector<AgentState> RolloutTrajectory(const World& world, const DetectionFunction& detection,
                                          DiffusionPolicy& policy, double h, int max_steps,
                                          uint64_t seed, uint32_t trajectory,
                                          size_t* decisions) {
  const DiffusionModel& m = policy.model();
  const int stride = m.policy.action_stride, executed = m.policy.executed_actions;
  const int keep = m.observation.observation_steps;
  const RandomStream detection_draws(seed, RandomStream::Purpose::kDetection);
  const RandomStream noise(seed, RandomStream::Purpose::kPolicy);
  std::vector<float> normals(policy.NormalsPerDecision()), actions(policy.ActionsSize());

  std::vector<AgentState> states{world.start};
  std::vector<ObservationFrame> history(1);
  history[0].state = world.start;
  history[0].goal = world.goal;
  NoticeObstacles(world, detection, detection_draws, trajectory, 0, 0.0, world.start,
                  history[0].detected);
  int t = 0;
  uint32_t decision = 0;
  bool done = false;
  while (!done) {
    FillNormals(noise, trajectory, decision++, normals);
    policy.Plan(history, normals, actions);
    for (int k = 0; k < executed && !done; ++k) {
      const AgentState from = states.back();
      const Vec2 d(actions[3 * k], actions[3 * k + 1]);
      const double dpsi = actions[3 * k + 2];
      for (int j = 1; j <= stride; ++j) {
        AgentState x = from;
        x.position = from.position + d * (static_cast<double>(j) / stride);
        x.psi = WrapAngle(from.psi + dpsi * j / stride);
        if (m.policy.body_fixed_sensor) x.phi = x.psi;
        else if (d.norm() > 1e-12) x.phi = std::atan2(d.y(), d.x());
        states.push_back(x);
        ++t;
        if (world.GoalReached(x.position) || t >= max_steps) {
          done = true;
          break;
        }
      }
      ObservationFrame frame;
      frame.state = states.back();
      frame.goal = world.goal;
      NoticeObstacles(world, detection, detection_draws, trajectory, t, t * h, frame.state,
                      frame.detected);
      history.push_back(std::move(frame));
      if (static_cast<int>(history.size()) > keep) history.erase(history.begin());
    }
  }
  if (decisions) *decisions += decision;
  return states;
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
  const AgentModel reference = PaperAgentModel();
  const std::vector<double> params = ParametersFromMap(reference, scenario.truth);
  const auto detection = reference.observation->Bind(params);
  const TrajectorySpec spec{scenario.h, scenario.max_steps, scenario.noise};
  const size_t n = static_cast<size_t>(options.trajectories);

  PolicyComparison out;
  std::vector<TrajectoryMetrics>& learned = out.learned_metrics;
  std::vector<TrajectoryMetrics>& ref = out.reference_metrics;
  learned.resize(n);
  ref.resize(n);
  out.frechet.resize(n);
  out.frechet_floor_at_goal.resize(n);
  if (options.keep_trajectories) out.learned_trajectories.resize(n);
  std::atomic<size_t> done{0}, decisions{0};
  std::mutex progress_mutex;
  const auto started = std::chrono::steady_clock::now();
  internal::ParallelFor(n, options.threads, [&](size_t i) {
    DiffusionPolicy worker(policy);  // its own scratch buffers; the copy is cheap
    const World world = DrawLayout(scenario, options.seed, static_cast<uint32_t>(i));
    size_t count = 0;
    const std::vector<AgentState> a = RolloutTrajectory(
        world, *detection, worker, scenario.h, scenario.max_steps, options.seed,
        static_cast<uint32_t>(i), &count);
    decisions += count;
    const std::vector<AgentState> b = SimulateTrajectory(world, reference, params, spec,
                                                         options.seed, static_cast<uint32_t>(i));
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
      std::lock_guard<std::mutex> lock(progress_mutex);
      options.progress(finished, n);
    }
  });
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
