#include "inference/simulator.h"

#include <atomic>
#include <mutex>
#include <stdexcept>

#include "inference/parallel.h"
#include "inference/random_stream.h"

namespace glimpse {

void NoticeObstacles(const World& world, const DetectionFunction& detection,
                     const RandomStream& detection_draws, uint32_t trajectory, int t,
                     double time, const AgentState& state,
                     std::vector<DetectedObstacle>& noticed) {
  noticed.clear();
  const LocalFrame frame(state.position, state.psi);
  for (size_t k = 0; k < world.obstacles.size(); ++k) {
    const Obstacle& o = world.obstacles[k];
    const Vec2 c = o.CentreAt(time);
    const Vec2 local = frame(c);
    const SensedObstacle sensed = MakeSensedObstacle(local.x(), local.y(), o.radius());
    const double q = detection.Probability(sensed);
    if (q > 0.0 && detection_draws.Uniform(trajectory, static_cast<uint32_t>(t),
                                           static_cast<uint32_t>(k)) < q)
      noticed.push_back({c, o.radius()});
  }
}

std::vector<AgentState> ContinueTrajectory(const World& world, const AgentModel& model,
                                           const DetectionFunction& detection,
                                           const TrajectorySpec& spec, uint64_t seed,
                                           uint32_t trajectory, const AgentState& from,
                                           int t0, int steps) {
  const RandomStream detection_draws(seed, RandomStream::Purpose::kDetection);
  const RandomStream noise_draws(seed, RandomStream::Purpose::kActionNoise);
  const int dim = model.dynamics->action_dim();
  const bool noisy = !spec.noise.IsNoiseFree();

  std::vector<AgentState> states{from};
  std::vector<DetectedObstacle> noticed;
  PolicyContext context{world.goal, 0.0};
  for (int t = t0; t < t0 + steps; ++t) {
    const AgentState& x = states.back();
    if (t > t0 && world.GoalReached(x.position)) break;
    context.time = t * spec.h;
    NoticeObstacles(world, detection, detection_draws, trajectory, t, context.time, x, noticed);
    Action u = model.policy->Act(x, context, noticed);
    if (noisy) {
      const auto a = noise_draws.Uniforms(trajectory, t, 0);
      const auto b = noise_draws.Uniforms(trajectory, t, 1);
      const double uniforms[8] = {a[0], a[1], a[2], a[3], b[0], b[1], b[2], b[3]};
      u = spec.noise.Sample(u, dim, uniforms);
    }
    states.push_back(model.dynamics->Step(x, u, spec.h));
  }
  return states;
}

std::vector<AgentState> SimulateTrajectory(const World& world, const AgentModel& model,
                                           std::span<const double> params,
                                           const TrajectorySpec& spec, uint64_t seed,
                                           uint32_t trajectory) {
  const auto detection = model.observation->Bind(params);
  return ContinueTrajectory(world, model, *detection, spec, seed, trajectory, world.start, 0,
                            spec.max_steps);
}

World DrawLayout(const Scenario& scenario, uint64_t seed, uint32_t index) {
  World world = scenario.world;
  world.obstacles.clear();
  const RandomStream layout(seed, RandomStream::Purpose::kLayout);
  const Vec2 lo = scenario.obstacle_region.min, span = scenario.obstacle_region.max - lo;
  for (int k = 0; k < scenario.num_obstacles; ++k) {
    const auto u = layout.Uniforms(index, 0, static_cast<uint32_t>(k));
    world.obstacles.push_back(Obstacle::Static(
        Vec2(lo.x() + span.x() * u[0], lo.y() + span.y() * u[1]), scenario.obstacle_radius));
  }
  return world;
}

std::vector<double> ParametersFromMap(const AgentModel& model,
                                      const std::map<std::string, double>& values) {
  std::vector<double> params;
  for (const ParameterSpec& spec : model.observation->parameters()) {
    const auto it = values.find(spec.name);
    if (it == values.end()) throw std::invalid_argument("no value for parameter " + spec.name);
    params.push_back(it->second);
  }
  return params;
}

Dataset SimulateScenario(const Scenario& scenario, const AgentModel& model,
                         const SimulationOptions& options) {
  if (scenario.trajectories < 1)
    throw std::invalid_argument("trajectories = " + std::to_string(scenario.trajectories) +
                                "; must be >= 1");
  if (scenario.max_steps < 1)
    throw std::invalid_argument("max_steps = " + std::to_string(scenario.max_steps) +
                                "; must be >= 1");
  const std::vector<double> params = ParametersFromMap(model, scenario.truth);
  model.observation->Bind(params);  // validates before any work

  Dataset data;
  data.info.scenario = scenario.name;
  data.info.seed = options.seed;
  data.info.h = scenario.h;
  data.info.max_steps = scenario.max_steps;
  data.info.dynamics = model.dynamics->name();
  data.info.observation_space = model.observation->space().name();
  data.info.policy = model.policy->name();
  data.info.truth = scenario.truth;
  data.info.noise = scenario.noise;
  data.trajectories.resize(static_cast<size_t>(scenario.trajectories));

  const TrajectorySpec spec{scenario.h, scenario.max_steps, scenario.noise};
  std::atomic<size_t> done{0};
  std::mutex progress_mutex;
  internal::ParallelFor(data.trajectories.size(), options.threads, [&](size_t i) {
    Trajectory& t = data.trajectories[i];
    t.world = DrawLayout(scenario, options.seed, static_cast<uint32_t>(i));
    t.states = SimulateTrajectory(t.world, model, params, spec, options.seed,
                                  static_cast<uint32_t>(i));
    const size_t n = ++done;
    if (options.progress && (n % 25 == 0 || n == data.trajectories.size())) {
      std::lock_guard<std::mutex> lock(progress_mutex);
      options.progress(n, data.trajectories.size());
    }
  });
  return data;
}

}  // namespace glimpse
