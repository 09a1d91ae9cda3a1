// Driving an agent with the learned diffusion policy, and comparing it with the
// reference policy on the same obstacle layouts.
//
// A roll-out starts at the world's start. At every decision the policy plans horizon
// displacements from the last observation frames; the first executed_actions are
// carried out, each spread evenly over action_stride simulation steps (so states are
// recorded at every step, as the simulator records them). After each action the agent
// senses: it notices obstacles exactly as the simulator does (NoticeObstacles, draws
// addressed by (seed, trajectory, step, obstacle)), so the policy sees only what its
// observation model lets it see. It stops at the goal or after max_steps steps.
// The diffusion noise comes from RandomStream(seed, kPolicy) at (trajectory, decision,
// index): a roll-out is a pure function of its seed, whatever the thread count and
// whatever roll-outs share its batch.
//
// Metrics per roll-out: reached the goal; collided (some step has an obstacle centre
// nearer than its radius plus agent_radius); proximity rate (fraction of steps within
// proximity_radius of some obstacle centre); left the world (some step outside the
// world's bounds; the paper's world has no walls, and the reference itself crosses
// them, past x = 640 or under y = 0); started inside an obstacle;
// normalised Frechet distance to the reference policy's trajectory on the same layout,
// observation model and seed.
//
//   PolicyComparison c = CompareWithReference(MakeScenario("paper-policy"), policy, {});
#pragma once

#include <cstdint>
#include <functional>
#include <vector>

#include "models/agent_model.h"
#include "models/dataset.h"
#include "models/diffusion/diffusion_policy.h"
#include "models/scenario.h"

namespace glimpse {

struct RolloutOptions {
  uint64_t seed = 1000;         // layouts, detections and diffusion noise
  int trajectories = 100;
  // Roll out layouts first_layout .. first_layout + trajectories - 1 of the seed (each
  // with its own draws): one layout of a large run, or a run in parts, gives the same
  // bits as the whole run gives there.
  uint64_t first_layout = 0;
  double agent_radius = 0.0;    // collision: centre distance < obstacle radius + this
  double proximity_radius = 20.0;
  int threads = 0;              // 0: all hardware threads
  // Roll-outs a thread runs side by side, planning their decisions as one batch
  // (DiffusionPolicy::PlanBatch): the network's weights are then read once a batch
  // instead of once a roll-out. Changes no result, only the speed.
  int batch = 8;
  bool keep_trajectories = false;  // fill PolicyComparison::learned_trajectories
  std::function<void(size_t, size_t)> progress;
};

struct TrajectoryMetrics {
  bool reached_goal = false;
  bool collided = false;
  bool left_world = false;  // some position outside world.bounds (the edge is inside)
  // The first position already collides. The paper's layouts do not keep obstacles
  // off the start (centres uniform over the world), and on such a layout the
  // reference policy may never get out of the obstacle it starts in.
  bool started_in_obstacle = false;
  double proximity_rate = 0.0;
};

struct RolloutSummary {
  double goal_rate = 0.0, collision_rate = 0.0, proximity_rate = 0.0, left_world_rate = 0.0;
};

struct PolicyComparison {
  double frechet_mean = 0.0, frechet_std = 0.0;  // normalised, population std
  std::vector<double> frechet;                   // per roll-out
  // The same over the layouts where the reference reached the goal (NaN if none):
  // where it does not, a learned policy that does ends far from it, and those few
  // layouts carry the mean.
  double frechet_mean_reference_reached = 0.0, frechet_std_reference_reached = 0.0;
  // The same over the layouts whose start no obstacle covers (NaN if none).
  double frechet_mean_start_clear = 0.0, frechet_std_start_clear = 0.0;
  // The least normalised Frechet distance any roll-out that reaches the goal can have
  // on each layout: the discrete Frechet distance couples the two last points, and one
  // within goal_tolerance of the goal is at least |reference end - goal| - goal_tolerance
  // from the reference's end (0 where the reference reached the goal). Its mean is the
  // floor under frechet_mean for a policy that reaches the goal everywhere.
  std::vector<double> frechet_floor_at_goal;  // per roll-out
  double frechet_floor_at_goal_mean = 0.0;
  RolloutSummary learned, reference;
  std::vector<TrajectoryMetrics> learned_metrics, reference_metrics;  // per roll-out
  double decisions_per_second = 0.0;             // learned policy, all threads
  // The learned policy's roll-outs, layout i at index i, when keep_trajectories is set.
  // The reference's are `SimulateScenario` with the same seed: same layouts, same draws.
  std::vector<Trajectory> learned_trajectories;
};

// One planned displacement (d, dpsi) carried out as a roll-out carries it out: spread
// evenly over `stride` simulation steps, one state appended a step (the sensor turning
// with the body when body_fixed_sensor, else the body facing the displacement), `t`
// counting them. True when the goal is reached or t reaches max_steps (it stops there).
bool ExecuteDisplacement(const World& world, const Vec2& d, double dpsi, int stride,
                         bool body_fixed_sensor, int max_steps, int& t,
                         std::vector<AgentState>& states);

// One roll-out of `policy` in `world`, detecting through `detection`.
std::vector<AgentState> RolloutTrajectory(const World& world, const DetectionFunction& detection,
                                          DiffusionPolicy& policy, double h, int max_steps,
                                          uint64_t seed, uint32_t trajectory,
                                          size_t* decisions = nullptr);

TrajectoryMetrics MeasureTrajectory(const World& world, std::span<const AgentState> states,
                                    double h, const RolloutOptions& options);

// Roll-outs of `policy` and of the scenario's reference agent (PaperAgentModel) on
// options.trajectories layouts DrawLayout(scenario, options.seed, options.first_layout
// + i), both observing with the scenario's truth; result i is that layout's.
PolicyComparison CompareWithReference(const Scenario& scenario, const DiffusionPolicy& policy,
                                      const RolloutOptions& options);

}  // namespace glimpse
