#include "models/diffusion/action_normalizer.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <vector>

namespace glimpse {
namespace {

TEST(ActionNormalizerTest, MapsRangeToUnitBoxAndBack) {
  const std::vector<float> actions = {0.0f, -2.0f, 0.5f,  //
                                      1.0f, 2.0f, 0.5f,   //
                                      0.5f, 0.0f, 0.5f};
  const ActionNormalizer n = ActionNormalizer::Fit(actions, 3);
  EXPECT_DOUBLE_EQ(n.min()[1], -2.0);
  EXPECT_DOUBLE_EQ(n.max()[0], 1.0);
  std::vector<float> x = actions;
  n.Normalize(x);
  EXPECT_FLOAT_EQ(x[0], -1.0f);
  EXPECT_FLOAT_EQ(x[3], 1.0f);
  EXPECT_FLOAT_EQ(x[6], 0.0f);
  EXPECT_FLOAT_EQ(x[1], -1.0f);
  EXPECT_FLOAT_EQ(x[7], 0.0f);
  EXPECT_FLOAT_EQ(x[2], 0.0f);  // constant dimension
  n.Unnormalize(x);
  for (size_t i = 0; i < x.size(); ++i) EXPECT_NEAR(x[i], actions[i], 1e-6);
}

TEST(ActionNormalizerTest, ConstantDimensionUnnormalisesToItsValue) {
  const ActionNormalizer n({0.0, 0.25}, {1.0, 0.25});
  std::vector<float> x = {0.3f, 0.9f};
  n.Unnormalize(x);
  EXPECT_FLOAT_EQ(x[1], 0.25f);
}

TEST(ActionNormalizerTest, RejectsBadRanges) {
  EXPECT_THROW(ActionNormalizer({1.0}, {0.0}), std::invalid_argument);
  EXPECT_THROW(ActionNormalizer({0.0}, {1.0, 2.0}), std::invalid_argument);
  EXPECT_THROW(ActionNormalizer::Fit(std::vector<float>{}, 3), std::invalid_argument);
}

}  // namespace
}  // namespace glimpse
