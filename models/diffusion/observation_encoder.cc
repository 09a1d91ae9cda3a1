#include "models/diffusion/observation_encoder.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <stdexcept>
#include <string>

namespace glimpse {

const char* PolicyFrameName(PolicyFrame frame) {
  switch (frame) {
    case PolicyFrame::kAgent: return "agent";
    case PolicyFrame::kGoal: return "goal";
    case PolicyFrame::kWorld: break;
  }
  return "world";
}

bool ParsePolicyFrame(const std::string& name, PolicyFrame* frame) {
  if (name == "world") *frame = PolicyFrame::kWorld;
  else if (name == "agent") *frame = PolicyFrame::kAgent;
  else if (name == "goal") *frame = PolicyFrame::kGoal;
  else return false;
  return true;
}

bool ObservationEncoderConfig::IsValid(std::string* why) const {
  auto fail = [&](const std::string& message) {
    if (why) *why = message;
    return false;
  };
  if (observation_steps < 1)
    return fail("observation_steps = " + std::to_string(observation_steps) + "; must be >= 1");
  // Bounded so that the frame's size (8 + 4 per obstacle, times the steps) is an int.
  if (max_obstacles < 0 || max_obstacles > 10000)
    return fail("max_obstacles = " + std::to_string(max_obstacles) + "; must be in [0, 10000]");
  if (observation_steps > 100)
    return fail("observation_steps = " + std::to_string(observation_steps) + "; at most 100");
  if (!(position_scale > 0.0) || !(obstacle_scale > 0.0))
    return fail("position_scale and obstacle_scale must be positive");
  return true;
}

namespace {

// The policy frame's turn from the world at the decision `now` (goal: the world's goal).
double FrameTurn(PolicyFrame frame, const AgentState& now, const Vec2& goal) {
  switch (frame) {
    case PolicyFrame::kAgent: return now.psi;
    case PolicyFrame::kGoal: {
      const Vec2 to = goal - now.position;
      return std::atan2(to.y(), to.x());
    }
    case PolicyFrame::kWorld: break;
  }
  return 0.0;
}

}  // namespace

void EncodeFrame(const ObservationFrame& frame, const AgentState& now,
                 const ObservationEncoderConfig& config, std::span<float> out) {
  if (out.size() != static_cast<size_t>(config.frame_dim()))
    throw std::invalid_argument("EncodeFrame: output has " + std::to_string(out.size()) +
                                " floats; frame_dim is " + std::to_string(config.frame_dim()));
  // World: the identity frame; agent and goal: a frame at `now`'s position.
  const bool local = config.frame != PolicyFrame::kWorld;
  const double turn = FrameTurn(config.frame, now, frame.goal);
  const LocalFrame view = local ? LocalFrame(now.position, turn) : LocalFrame(Vec2::Zero(), 0.0);
  const Vec2 p = frame.state.position;
  const Vec2 at = view(p) / config.position_scale;
  // Offsets are from the frame's own position in the world frame, from the decision's
  // position in the agent and goal frames (where the agent is now is what it acts from).
  const Vec2 from = local ? now.position : p;
  const Vec2 g = view.Rotate(frame.goal - from) / config.position_scale;
  const float head[8] = {
      static_cast<float>(at.x()),
      static_cast<float>(at.y()),
      static_cast<float>(std::cos(frame.state.phi - turn)),
      static_cast<float>(std::sin(frame.state.phi - turn)),
      static_cast<float>(std::cos(frame.state.psi - turn)),
      static_cast<float>(std::sin(frame.state.psi - turn)),
      static_cast<float>(g.x()),
      static_cast<float>(g.y())};
  std::copy(head, head + 8, out.begin());
  std::fill(out.begin() + 8, out.end(), 0.0f);

  // Nearest to the agent when it detected them.
  std::vector<size_t> order(frame.detected.size());
  std::iota(order.begin(), order.end(), 0);
  auto distance = [&](size_t k) { return (frame.detected[k].centre - p).squaredNorm(); };
  std::stable_sort(order.begin(), order.end(),
                   [&](size_t a, size_t b) { return distance(a) < distance(b); });
  const size_t slots = std::min(order.size(), static_cast<size_t>(config.max_obstacles));
  for (size_t s = 0; s < slots; ++s) {
    const DetectedObstacle& o = frame.detected[order[s]];
    const Vec2 d = view.Rotate(o.centre - from) / config.obstacle_scale;
    float* slot = out.data() + 8 + 4 * s;
    slot[0] = static_cast<float>(d.x());
    slot[1] = static_cast<float>(d.y());
    slot[2] = static_cast<float>(o.radius / config.obstacle_scale);
    slot[3] = 1.0f;
  }
}

void EncodeFrame(const ObservationFrame& frame, const ObservationEncoderConfig& config,
                 std::span<float> out) {
  EncodeFrame(frame, frame.state, config, out);
}

void EncodeHistory(std::span<const ObservationFrame> history,
                   const ObservationEncoderConfig& config, std::span<float> out) {
  if (history.empty()) throw std::invalid_argument("EncodeHistory: no observation frames");
  if (out.size() != static_cast<size_t>(config.cond_dim()))
    throw std::invalid_argument("EncodeHistory: output has " + std::to_string(out.size()) +
                                " floats; cond_dim is " + std::to_string(config.cond_dim()));
  const int n = config.observation_steps, f = config.frame_dim();
  const int available = static_cast<int>(history.size());
  for (int j = 0; j < n; ++j) {
    // Slot j holds the frame n-1-j steps before now, or the oldest one available.
    const int back = std::min(n - 1 - j, available - 1);
    EncodeFrame(history[available - 1 - back], history.back().state, config,
                out.subspan(j * f, f));
  }
}

namespace {

template <bool kToWorld>
void RotateActions(const ObservationEncoderConfig& config, const AgentState& now,
                   const Vec2& goal, std::span<float> actions) {
  if (actions.size() % 3 != 0)
    throw std::invalid_argument("actions: " + std::to_string(actions.size()) +
                                " floats are not (dx, dy, dpsi) triples");
  if (config.frame == PolicyFrame::kWorld) return;
  const LocalFrame view(now.position, FrameTurn(config.frame, now, goal));
  for (size_t i = 0; i < actions.size(); i += 3) {
    const Vec2 d(actions[i], actions[i + 1]);
    const Vec2 r = kToWorld ? view.Unrotate(d) : view.Rotate(d);
    actions[i] = static_cast<float>(r.x());
    actions[i + 1] = static_cast<float>(r.y());
  }
}

}  // namespace

void ActionsToPolicyFrame(const ObservationEncoderConfig& config, const AgentState& now,
                          const Vec2& goal, std::span<float> actions) {
  RotateActions<false>(config, now, goal, actions);
}

void ActionsToWorld(const ObservationEncoderConfig& config, const AgentState& now,
                    const Vec2& goal, std::span<float> actions) {
  RotateActions<true>(config, now, goal, actions);
}

}  // namespace glimpse
