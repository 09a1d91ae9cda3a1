// The U-Net's reordered convolutions (models/diffusion/torch/unet_convolutions.h)
// against LibTorch's own modules on the same weights: outputs and every gradient.
#include "models/diffusion/torch/unet_convolutions.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

namespace glimpse {
namespace {

namespace nn = torch::nn;
using ::testing::HasSubstr;
constexpr double kAgreement = 1e-5;  // max |ours - LibTorch's| / max(1, max |LibTorch's|)

double RelativeDifference(const torch::Tensor& ours, const torch::Tensor& theirs) {
  const double scale = std::max(1.0, theirs.abs().max().item<double>());
  return (ours - theirs).abs().max().item<double>() / scale;
}

struct Gradients {
  torch::Tensor y, dx, dw, db;
};

// y = f(x) and the gradients of sum(y * g), with g fixed by the seed.
template <typename Module, typename F>
Gradients RunAndDifferentiate(Module& m, const torch::Tensor& x0, F f,
                              bool input_gradient = true) {
  torch::Tensor x = x0.clone().set_requires_grad(input_gradient);
  for (auto& p : m->parameters()) p.mutable_grad() = torch::Tensor();
  torch::Tensor y = f(x);
  torch::manual_seed(99);
  (y * torch::randn(y.sizes())).sum().backward();
  return {y.detach(), input_gradient ? x.grad() : torch::Tensor(), m->weight.grad().clone(),
          m->bias.grad().clone()};
}

void ExpectSameConvAgrees(int in, int out, int kernel, int length, bool input_gradient) {
  SCOPED_TRACE(testing::Message() << in << " -> " << out << ", kernel " << kernel
                                  << ", length " << length);
  torch::manual_seed(in + out + kernel + length);
  nn::Conv1d conv(nn::Conv1dOptions(in, out, kernel).padding(kernel / 2));
  const torch::Tensor x = torch::randn({7, in, length});
  auto reordered = [&](const torch::Tensor& v) { return SameConv1d(conv, v); };
  auto module = [&](const torch::Tensor& v) { return conv(v); };
  const Gradients ours = RunAndDifferentiate(conv, x, reordered, input_gradient);
  const Gradients theirs = RunAndDifferentiate(conv, x, module, input_gradient);
  EXPECT_LT(RelativeDifference(ours.y, theirs.y), kAgreement);
  if (input_gradient) {
    EXPECT_LT(RelativeDifference(ours.dx, theirs.dx), kAgreement);
  }
  EXPECT_LT(RelativeDifference(ours.dw, theirs.dw), kAgreement);
  EXPECT_LT(RelativeDifference(ours.db, theirs.db), kAgreement);
}

TEST(SameConv1dTest, MatchesTheModuleWhereTheWeightGradientIsAProduct) {
  ASSERT_EQ(kGemmWeightGradientMaxLength, 4);
  ExpectSameConvAgrees(16, 24, 5, 4, true);
  ExpectSameConvAgrees(9, 6, 5, 3, true);   // narrower than the kernel's reach
  ExpectSameConvAgrees(5, 8, 3, 1, true);
  ExpectSameConvAgrees(7, 10, 5, 4, false);  // the network's first layer: no input gradient
}

TEST(SameConv1dTest, MatchesTheModuleWhereItIsLibTorchsOwn) {
  ExpectSameConvAgrees(16, 24, 5, 16, true);
  ExpectSameConvAgrees(12, 12, 1, 4, true);  // 1 x 1: nothing to gain
}

TEST(SameConv1dTest, WeightGradientHasTheSameBitsOnOneAndTwoThreads) {
  torch::manual_seed(3);
  nn::Conv1d conv(nn::Conv1dOptions(32, 48, 5).padding(2));
  const torch::Tensor x = torch::randn({64, 32, 4});
  auto reordered = [&](const torch::Tensor& v) { return SameConv1d(conv, v); };
  const int threads = at::get_num_threads();
  at::set_num_threads(1);
  const Gradients one = RunAndDifferentiate(conv, x, reordered);
  at::set_num_threads(2);
  const Gradients two = RunAndDifferentiate(conv, x, reordered);
  at::set_num_threads(threads);
  EXPECT_TRUE(torch::equal(one.dw, two.dw));
}

TEST(SameConv1dTest, RefusesAConvolutionThatIsNotSamePadded) {
  nn::Conv1d strided(nn::Conv1dOptions(4, 4, 3).stride(2).padding(1));
  nn::Conv1d unpadded(nn::Conv1dOptions(4, 4, 5));
  const torch::Tensor x = torch::randn({2, 4, 4});
  for (nn::Conv1d* c : {&strided, &unpadded}) {
    try {
      SameConv1d(*c, x);
      ADD_FAILURE() << "accepted";
    } catch (const std::invalid_argument& e) {
      EXPECT_THAT(e.what(), HasSubstr("same-padded"));
    }
  }
}

TEST(Upsample2xTest, MatchesConvTranspose1d) {
  for (int length : {1, 4, 8}) {
    SCOPED_TRACE(length);
    torch::manual_seed(length);
    nn::ConvTranspose1d up(nn::ConvTranspose1dOptions(12, 10, 4).stride(2).padding(1));
    const torch::Tensor x = torch::randn({5, 12, length});
    auto reordered = [&](const torch::Tensor& v) { return Upsample2x(up, v); };
    auto module = [&](const torch::Tensor& v) { return up(v); };
    const Gradients ours = RunAndDifferentiate(up, x, reordered);
    const Gradients theirs = RunAndDifferentiate(up, x, module);
    ASSERT_EQ(ours.y.sizes(), theirs.y.sizes());
    EXPECT_LT(RelativeDifference(ours.y, theirs.y), kAgreement);
    EXPECT_LT(RelativeDifference(ours.dx, theirs.dx), kAgreement);
    EXPECT_LT(RelativeDifference(ours.dw, theirs.dw), kAgreement);
    EXPECT_LT(RelativeDifference(ours.db, theirs.db), kAgreement);
  }
}

TEST(Upsample2xTest, RefusesAnotherTransposedConvolution) {
  nn::ConvTranspose1d up(nn::ConvTranspose1dOptions(4, 4, 3).stride(2).padding(1));
  try {
    Upsample2x(up, torch::randn({2, 4, 4}));
    ADD_FAILURE() << "accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_THAT(e.what(), HasSubstr("kernel 4, stride 2, padding 1"));
  }
}

}  // namespace
}  // namespace glimpse
