// The LibTorch U-Net (models/diffusion/torch/unet_module.h) against the Eigen forward
// pass (models/diffusion/unet_forward.h) on the same weights, so the network that is
// trained and the network that drives the agent can never drift apart.
#include "models/diffusion/torch/unet_module.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <iomanip>
#include <set>
#include <sstream>

#include "models/diffusion/unet_forward.h"
#include "test/models/diffusion/unet_test_weights.h"

namespace glimpse {
namespace {

using ::testing::HasSubstr;
constexpr double kAgreement = 1e-4;  // max |torch - eigen|, float32 both

UnetConfig Default() {
  UnetConfig c;
  c.cond_dim = 48;
  return c;
}

// The default network with cross-attention on the default encoder's observation: 2
// frames of 28 floats, one token each.
UnetConfig DefaultCrossAttention() {
  UnetConfig c;
  c.conditioning = UnetConditioning::kCrossAttention;
  c.cond_dim = 56;
  c.cond_tokens = 2;
  return c;
}

// Max |torch - eigen| over a few steps and inputs; expects it below kAgreement x
// max(1, max |torch|). On RandomUnetWeights, or with module_weights on the module's
// own initialisation.
// With WeightPrecision::kHalf the Eigen pass gets the weights as they are and LibTorch
// the same weights with the convolutions' rounded to half: the Eigen pass must round
// them itself, and compute in float from there.
double ExpectAgreement(const UnetConfig& config, uint32_t seed, bool module_weights = false,
                       WeightPrecision precision = WeightPrecision::kFloat) {
  torch::manual_seed(seed);
  UnetModule net(config);
  const TensorMap weights =
      module_weights ? ExportWeights(*net) : RandomUnetWeights(config, seed, 1.0f);
  ImportWeights(precision == WeightPrecision::kHalf ? RoundConvolutionWeightsToHalf(weights)
                                                    : weights,
                *net);
  UnetForward eigen(config, weights, precision);
  torch::manual_seed(seed);
  const int n = config.horizon * config.action_dim;
  double max_difference = 0.0;
  for (int t : {0, 9, 57, 99}) {
    const torch::Tensor x = torch::randn({1, config.horizon, config.action_dim});
    const torch::Tensor cond = torch::randn({1, config.cond_dim});
    torch::Tensor expected;
    {
      torch::NoGradGuard no_grad;
      expected = net->forward(x, torch::full({1}, t, torch::kLong), cond).contiguous();
    }
    std::vector<float> eps(n);
    eigen.SetCondition({cond.data_ptr<float>(), static_cast<size_t>(config.cond_dim)});
    eigen.PredictNoise(t, {x.data_ptr<float>(), static_cast<size_t>(n)}, eps);
    double worst = 0.0, scale = 0.0;
    for (int i = 0; i < n; ++i) {
      worst = std::max(worst, std::abs(static_cast<double>(eps[i] - expected.data_ptr<float>()[i])));
      scale = std::max(scale, std::abs(static_cast<double>(expected.data_ptr<float>()[i])));
    }
    EXPECT_LT(worst, kAgreement * std::max(1.0, scale)) << "t = " << t;
    max_difference = std::max(max_difference, worst);
  }
  return max_difference;
}

TEST(UnetModuleTest, ParameterNamesAreTheModelFilesContract) {
  for (const UnetConfig& config :
       {SmallUnetConfig(), Default(), SmallCrossAttentionConfig(), DefaultCrossAttention()}) {
    UnetModule net(config);
    std::set<std::string> torch_names, header_names;
    for (const auto& p : net->named_parameters()) torch_names.insert(p.key());
    for (const UnetParameter& p : UnetParameters(config)) header_names.insert(p.name);
    EXPECT_EQ(torch_names, header_names);
  }
}

TEST(UnetModuleTest, EigenForwardMatchesLibTorchSmall) { ExpectAgreement(SmallUnetConfig(), 3); }
TEST(UnetModuleTest, EigenForwardMatchesLibTorchDefault) { ExpectAgreement(Default(), 4); }
TEST(UnetModuleTest, HalfWeightsMatchLibTorchOnTheRoundedWeights) {
  ExpectAgreement(Default(), 7, false, WeightPrecision::kHalf);
  ExpectAgreement(DefaultCrossAttention(), 8, false, WeightPrecision::kHalf);
}

// On the module's own initial weights (what training starts from) and on random ones
// with non-zero biases everywhere; the measured difference is recorded in the XML.
std::string Scientific(double x) {
  std::ostringstream s;
  s << std::scientific << std::setprecision(2) << x;
  return s.str();
}

TEST(UnetModuleTest, CrossAttentionEigenForwardMatchesLibTorchSmall) {
  RecordProperty("max_abs_difference_initial",
                 Scientific(ExpectAgreement(SmallCrossAttentionConfig(), 5, true)));
  RecordProperty("max_abs_difference_random",
                 Scientific(ExpectAgreement(SmallCrossAttentionConfig(), 6)));
}
TEST(UnetModuleTest, CrossAttentionEigenForwardMatchesLibTorchDefault) {
  RecordProperty("max_abs_difference_initial",
                 Scientific(ExpectAgreement(DefaultCrossAttention(), 7, true)));
  RecordProperty("max_abs_difference_random",
                 Scientific(ExpectAgreement(DefaultCrossAttention(), 8)));
}

// CrossAttention is torch::nn::MultiheadAttention(channels, heads, kdim = vdim =
// token_dim) with the weights moved over as unet_config.h says, whichever way that
// module names them.
void ExpectMultiheadAttention(int channels, int token_dim, int heads) {
  torch::NoGradGuard no_grad;
  torch::manual_seed(channels * 100 + token_dim);
  CrossAttention mine(channels, token_dim, heads);
  for (auto& p : mine->named_parameters()) p.value().uniform_(-0.5, 0.5);  // biases too
  torch::nn::MultiheadAttention mha(
      torch::nn::MultiheadAttentionOptions(channels, heads).kdim(token_dim).vdim(token_dim));
  std::set<std::string> names;
  for (const auto& p : mha->named_parameters()) names.insert(p.key());
  const auto w = mine->named_parameters();
  auto mha_p = mha->named_parameters();
  if (token_dim == channels) {  // one packed projection
    EXPECT_EQ(names, (std::set<std::string>{"in_proj_weight", "in_proj_bias",
                                            "out_proj.weight", "out_proj.bias"}));
    mha_p["in_proj_weight"].copy_(
        torch::cat({w["query.weight"], w["key.weight"], w["value.weight"]}, 0));
  } else {
    EXPECT_EQ(names, (std::set<std::string>{"q_proj_weight", "k_proj_weight",
                                            "v_proj_weight", "in_proj_bias",
                                            "out_proj.weight", "out_proj.bias"}));
    mha_p["q_proj_weight"].copy_(w["query.weight"]);
    mha_p["k_proj_weight"].copy_(w["key.weight"]);
    mha_p["v_proj_weight"].copy_(w["value.weight"]);
  }
  mha_p["in_proj_bias"].copy_(torch::cat({w["query.bias"], w["key.bias"], w["value.bias"]}));
  mha_p["out_proj.weight"].copy_(w["out.weight"]);
  mha_p["out_proj.bias"].copy_(w["out.bias"]);

  const torch::Tensor h = torch::randn({2, channels, 5});         // [B, C, L]
  const torch::Tensor memory = torch::randn({2, 3, token_dim});  // [B, tokens, T]
  const torch::Tensor ours = mine->forward(h, memory);
  // MultiheadAttention takes [sequence, batch, features].
  const torch::Tensor kv = memory.transpose(0, 1);
  const torch::Tensor theirs =
      std::get<0>(mha->forward(h.permute({2, 0, 1}), kv, kv)).permute({1, 2, 0});
  EXPECT_LT((ours - theirs).abs().max().item<double>(), kAgreement)
      << channels << " channels, tokens of " << token_dim;
}

TEST(UnetModuleTest, CrossAttentionIsTorchMultiheadAttention) {
  ExpectMultiheadAttention(16, 6, 2);   // q/k/v_proj_weight
  ExpectMultiheadAttention(16, 16, 4);  // in_proj_weight: token_dim == channels
}

TEST(UnetModuleTest, ExportImportRoundTrip) {
  UnetModule a(SmallUnetConfig()), b(SmallUnetConfig());
  ImportWeights(ExportWeights(*a), *b);
  const TensorMap wa = ExportWeights(*a), wb = ExportWeights(*b);
  for (const auto& [name, t] : wa) EXPECT_EQ(wb.at(name).values, t.values) << name;
}

TEST(UnetModuleTest, ImportRefusesMissingAndMisshapenWeights) {
  UnetModule net(SmallUnetConfig());
  TensorMap w = RandomUnetWeights(SmallUnetConfig(), 1, 1.0f);
  TensorMap missing = w;
  missing.erase("mid.0.film.weight");
  try {
    ImportWeights(missing, *net);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_THAT(e.what(), HasSubstr("mid.0.film.weight"));
  }
  w["final.out.bias"].shape = {4};
  w["final.out.bias"].values.resize(4);
  try {
    ImportWeights(w, *net);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_THAT(e.what(), HasSubstr("final.out.bias has shape [4]"));
  }
}

}  // namespace
}  // namespace glimpse
