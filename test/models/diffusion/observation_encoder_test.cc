#include "models/diffusion/observation_encoder.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

namespace glimpse {
namespace {

TEST(ObservationEncoderTest, FrameByHandNearestFirstAndMasked) {
  ObservationEncoderConfig c;
  c.max_obstacles = 2;
  c.position_scale = 100.0;
  c.obstacle_scale = 10.0;
  ObservationFrame f;
  f.state.position = Vec2(10, 20);
  f.state.phi = 0.5;
  f.state.psi = -0.25;
  f.goal = Vec2(110, 70);
  f.detected = {{Vec2(40, 20), 5.0}, {Vec2(10, 30), 2.0}, {Vec2(90, 90), 1.0}};
  std::vector<float> out(c.frame_dim());
  ASSERT_EQ(out.size(), 16u);
  EncodeFrame(f, c, out);
  const std::vector<float> expected = {0.1f, 0.2f, std::cos(0.5f), std::sin(0.5f),
                                       std::cos(-0.25f), std::sin(-0.25f), 1.0f, 0.5f,
                                       // nearest: (10, 30) at 10, then (40, 20) at 30
                                       0.0f, 1.0f, 0.2f, 1.0f, 3.0f, 0.0f, 0.5f, 1.0f};
  for (size_t i = 0; i < out.size(); ++i) EXPECT_NEAR(out[i], expected[i], 1e-6) << i;

  f.detected.clear();
  EncodeFrame(f, c, out);
  for (size_t i = 8; i < out.size(); ++i) EXPECT_EQ(out[i], 0.0f);  // nothing seen
}

TEST(ObservationEncoderTest, HistoryOldestFirstRepeatingTheFirstFrame) {
  ObservationEncoderConfig c;
  c.max_obstacles = 0;
  c.observation_steps = 3;
  c.position_scale = 1.0;
  std::vector<ObservationFrame> h(2);
  h[0].state.position = Vec2(1, 0);
  h[1].state.position = Vec2(2, 0);
  std::vector<float> out(c.cond_dim());
  EncodeHistory(h, c, out);
  EXPECT_EQ(out[0], 1.0f);   // repeated oldest
  EXPECT_EQ(out[8], 1.0f);   // oldest
  EXPECT_EQ(out[16], 2.0f);  // now
  EXPECT_THROW(EncodeHistory(std::span<const ObservationFrame>(), c, out), std::invalid_argument);
  std::vector<float> short_out(3);
  EXPECT_THROW(EncodeHistory(h, c, short_out), std::invalid_argument);
}

}  // namespace
}  // namespace glimpse
