// Tests for models/diffusion/unet_config.h: the conditioning names, and that IsValid
// names each violated constraint (the cross-attention ones only bind cross-attention).
#include "models/diffusion/unet_config.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <string>

#include "test/models/diffusion/unet_test_weights.h"

namespace glimpse {
namespace {

using ::testing::HasSubstr;

std::string Why(const UnetConfig& config) {
  std::string why;
  return config.IsValid(&why) ? "(valid)" : why;
}

TEST(UnetConfigTest, ConditioningNamesRoundTrip) {
  for (UnetConditioning c : {UnetConditioning::kFilm, UnetConditioning::kCrossAttention}) {
    UnetConditioning parsed = c == UnetConditioning::kFilm ? UnetConditioning::kCrossAttention
                                                           : UnetConditioning::kFilm;
    ASSERT_TRUE(ParseUnetConditioning(UnetConditioningName(c), &parsed));
    EXPECT_EQ(parsed, c);
  }
  EXPECT_STREQ(UnetConditioningName(UnetConditioning::kCrossAttention), "cross_attention");
  UnetConditioning untouched = UnetConditioning::kFilm;
  EXPECT_FALSE(ParseUnetConditioning("attention", &untouched));
  EXPECT_EQ(untouched, UnetConditioning::kFilm);
}

TEST(UnetConfigTest, DefaultIsFilmAndCrossAttentionFieldsDoNotBindIt) {
  UnetConfig film = SmallUnetConfig();  // cond_dim 5, cond_tokens 0: no split
  EXPECT_EQ(film.conditioning, UnetConditioning::kFilm);
  film.attention_heads = 3;  // does not divide 8
  EXPECT_EQ(Why(film), "(valid)");
  EXPECT_EQ(Why(SmallCrossAttentionConfig()), "(valid)");
}

TEST(UnetConfigTest, CrossAttentionConstraintsAreNamed) {
  UnetConfig c = SmallCrossAttentionConfig();
  c.attention_heads = 0;
  EXPECT_THAT(Why(c), HasSubstr("attention_heads = 0; must be >= 1"));
  c.attention_heads = 3;  // 8 channels do not split into 3 heads
  EXPECT_THAT(Why(c), HasSubstr("down_dims entry 8 is not a multiple of attention_heads = 3"));

  c = SmallCrossAttentionConfig();
  c.cond_tokens = 4;  // cond_dim 6
  EXPECT_THAT(Why(c), HasSubstr("cond_tokens = 4; must be >= 1 and divide cond_dim = 6"));
  c.cond_tokens = 0;  // unresolved "one a frame"
  EXPECT_THAT(Why(c), HasSubstr("cond_tokens = 0; must be >= 1"));
  c.cond_dim = 0;
  EXPECT_EQ(Why(c), "(valid)");  // the step token alone
  c.cond_tokens = 2;
  EXPECT_THAT(Why(c), HasSubstr("cond_tokens = 2; must be 0 when cond_dim = 0"));

  c = SmallCrossAttentionConfig();
  c.token_dim = 0;
  EXPECT_THAT(Why(c), HasSubstr("token_dim = 0; must be in [1, 8192]"));
}

}  // namespace
}  // namespace glimpse
