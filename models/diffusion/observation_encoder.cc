#include "models/diffusion/observation_encoder.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <stdexcept>
#include <string>

namespace glimpse {

bool ObservationEncoderConfig::IsValid(std::string* why) const {
  auto fail = [&](const std::string& message) {
    if (why) *why = message;
    return false;
  };
  if (observation_steps < 1)
    return fail("observation_steps = " + std::to_string(observation_steps) + "; must be >= 1");
  if (max_obstacles < 0)
    return fail("max_obstacles = " + std::to_string(max_obstacles) + "; must be >= 0");
  if (!(position_scale > 0.0) || !(obstacle_scale > 0.0))
    return fail("position_scale and obstacle_scale must be positive");
  return true;
}

void EncodeFrame(const ObservationFrame& frame, const ObservationEncoderConfig& config,
                 std::span<float> out) {
  if (out.size() != static_cast<size_t>(config.frame_dim()))
    throw std::invalid_argument("EncodeFrame: output has " + std::to_string(out.size()) +
                                " floats; frame_dim is " + std::to_string(config.frame_dim()));
  const Vec2 p = frame.state.position;
  const Vec2 g = (frame.goal - p) / config.position_scale;
  const float head[8] = {
      static_cast<float>(p.x() / config.position_scale),
      static_cast<float>(p.y() / config.position_scale),
      static_cast<float>(std::cos(frame.state.phi)),
      static_cast<float>(std::sin(frame.state.phi)),
      static_cast<float>(std::cos(frame.state.psi)),
      static_cast<float>(std::sin(frame.state.psi)),
      static_cast<float>(g.x()),
      static_cast<float>(g.y())};
  std::copy(head, head + 8, out.begin());
  std::fill(out.begin() + 8, out.end(), 0.0f);

  std::vector<size_t> order(frame.detected.size());
  std::iota(order.begin(), order.end(), 0);
  auto distance = [&](size_t k) { return (frame.detected[k].centre - p).squaredNorm(); };
  std::stable_sort(order.begin(), order.end(),
                   [&](size_t a, size_t b) { return distance(a) < distance(b); });
  const size_t slots = std::min(order.size(), static_cast<size_t>(config.max_obstacles));
  for (size_t s = 0; s < slots; ++s) {
    const DetectedObstacle& o = frame.detected[order[s]];
    const Vec2 d = (o.centre - p) / config.obstacle_scale;
    float* slot = out.data() + 8 + 4 * s;
    slot[0] = static_cast<float>(d.x());
    slot[1] = static_cast<float>(d.y());
    slot[2] = static_cast<float>(o.radius / config.obstacle_scale);
    slot[3] = 1.0f;
  }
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
    EncodeFrame(history[available - 1 - back], config, out.subspan(j * f, f));
  }
}

}  // namespace glimpse
