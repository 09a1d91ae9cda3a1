// The LibTorch U-Net (models/diffusion/torch/unet_module.h) against the Eigen forward
// pass (models/diffusion/unet_forward.h) on the same weights, so the network that is
// trained and the network that drives the agent can never drift apart.
#include "models/diffusion/torch/unet_module.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <set>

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

void ExpectAgreement(const UnetConfig& config, uint32_t seed) {
  const TensorMap weights = RandomUnetWeights(config, seed, 1.0f);
  UnetModule net(config);
  ImportWeights(weights, *net);
  UnetForward eigen(config, weights);
  torch::manual_seed(seed);
  const int n = config.horizon * config.action_dim;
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
  }
}

TEST(UnetModuleTest, ParameterNamesAreTheModelFilesContract) {
  for (const UnetConfig& config : {SmallUnetConfig(), Default()}) {
    UnetModule net(config);
    std::set<std::string> torch_names, header_names;
    for (const auto& p : net->named_parameters()) torch_names.insert(p.key());
    for (const UnetParameter& p : UnetParameters(config)) header_names.insert(p.name);
    EXPECT_EQ(torch_names, header_names);
  }
}

TEST(UnetModuleTest, EigenForwardMatchesLibTorchSmall) { ExpectAgreement(SmallUnetConfig(), 3); }
TEST(UnetModuleTest, EigenForwardMatchesLibTorchDefault) { ExpectAgreement(Default(), 4); }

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
