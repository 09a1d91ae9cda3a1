// What the diffusion policy is conditioned on: the last few observation frames, each
// the agent's own state, the goal, and the obstacles its observation model reported
// as detected at that step, never the others.
//
// One frame, frame_dim() = 8 + 4 max_obstacles floats:
//   p / position_scale (2), cos phi, sin phi, cos psi, sin psi,
//   (goal - p) / position_scale (2),
//   then for the max_obstacles nearest detected obstacles, nearest first:
//   (c - p) / obstacle_scale (2), radius / obstacle_scale, 1 (present);
//   empty slots are all zero (the mask is the 1).
// The conditioning vector is the frames oldest first: observation_steps * frame_dim().
// Before the first step of a trajectory the first frame is repeated.
//
// PolicyFrame::kAgent expresses every frame of a decision, and the actions it plans,
// in the agent's frame at the decision: origin at the current position, x along the
// current psi. Then p is the frame's position in it (0 now), phi and psi are relative
// to the current psi, and goal and obstacle offsets are from the current position,
// rotated. The reference policy is invariant under moving and turning the whole
// scene, and this frame gives the network that invariance instead of making it learn
// it; action displacements (dx, dy) are forward and leftward, dpsi unchanged.
//
// PolicyFrame::kGoal is the same with x along the direction from the current position
// to the goal instead of psi (angles, goal and obstacle offsets and actions all turned
// by it; at the goal itself the world's x). Invariant in the same way, it does not
// tie obstacle offsets to the sensor's heading, so an obstacle in a wider cone than
// the training one can lie at offsets seen at other headings, where in the agent frame
// it lies outside every offset seen. Measured with the best recipe it did not roll out
// better than the agent frame (benchmarks/results/diffusion_policy.md).
#pragma once

#include <span>
#include <string>
#include <vector>

#include "models/agent_state.h"
#include "models/policy.h"

namespace glimpse {

struct ObservationFrame {
  AgentState state;
  Vec2 goal = Vec2::Zero();
  std::vector<DetectedObstacle> detected;
};

enum class PolicyFrame { kWorld, kAgent, kGoal };
const char* PolicyFrameName(PolicyFrame frame);  // "world", "agent", "goal"
bool ParsePolicyFrame(const std::string& name, PolicyFrame* frame);

struct ObservationEncoderConfig {
  int observation_steps = 2;
  int max_obstacles = 5;          // nearest detected obstacles encoded; farther dropped
  double position_scale = 640.0;  // world units per feature unit (agent, goal)
  double obstacle_scale = 100.0;  // world units per feature unit (obstacle offsets)
  PolicyFrame frame = PolicyFrame::kWorld;  // of observations and actions (above)

  int frame_dim() const { return 8 + 4 * max_obstacles; }
  int cond_dim() const { return observation_steps * frame_dim(); }
  bool IsValid(std::string* why) const;
  bool operator==(const ObservationEncoderConfig&) const = default;
};

// Writes config.frame_dim() floats to `out`; `now` is the agent's state at the
// decision (the origin of PolicyFrame::kAgent and kGoal; kWorld ignores it).
void EncodeFrame(const ObservationFrame& frame, const AgentState& now,
                 const ObservationEncoderConfig& config, std::span<float> out);
// The frame seen from its own state.
void EncodeFrame(const ObservationFrame& frame, const ObservationEncoderConfig& config,
                 std::span<float> out);

// The conditioning vector from the most recent frames (history.back() is now); fewer
// than observation_steps frames repeat the oldest. Throws on an empty history.
void EncodeHistory(std::span<const ObservationFrame> history,
                   const ObservationEncoderConfig& config, std::span<float> out);

// Action displacements (dx, dy, dpsi) triples, in place: from the world into the
// policy's frame at `now` (with the world's `goal`, which kGoal turns to), and back.
// Identities for PolicyFrame::kWorld.
void ActionsToPolicyFrame(const ObservationEncoderConfig& config, const AgentState& now,
                          const Vec2& goal, std::span<float> actions);
void ActionsToWorld(const ObservationEncoderConfig& config, const AgentState& now,
                    const Vec2& goal, std::span<float> actions);

}  // namespace glimpse
