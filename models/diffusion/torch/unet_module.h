// The conditional 1-D U-Net (unet_config.h) as a LibTorch module, for training. Its
// parameter names are exactly the model file's, so ExportWeights / ImportWeights move
// weights between it and the Eigen forward pass (unet_forward.h) without renaming.
//
//   UnetModule net(config);
//   torch::Tensor eps = net->forward(noisy_actions /* [B, horizon, action_dim] */,
//                                    steps /* [B] int64 */, cond /* [B, cond_dim] */);
#pragma once

#include <torch/torch.h>

#include "models/diffusion/float_tensor.h"
#include "models/diffusion/unet_config.h"

namespace glimpse {

class ResidualBlockImpl : public torch::nn::Module {
 public:
  ResidualBlockImpl(int in, int out, int cond_dim, int kernel, int groups);
  torch::Tensor forward(const torch::Tensor& x, const torch::Tensor& cond);

 private:
  int out_;
  torch::nn::Conv1d conv0_{nullptr}, conv1_{nullptr}, residual_{nullptr};
  torch::nn::GroupNorm norm0_{nullptr}, norm1_{nullptr};
  torch::nn::Linear film_{nullptr};
};
TORCH_MODULE(ResidualBlock);

class UnetModuleImpl : public torch::nn::Module {
 public:
  explicit UnetModuleImpl(const UnetConfig& config);
  torch::Tensor forward(const torch::Tensor& x, const torch::Tensor& steps,
                        const torch::Tensor& cond);
  const UnetConfig& config() const { return config_; }

 private:
  torch::Tensor StepFeature(const torch::Tensor& steps);

  UnetConfig config_;
  torch::nn::Linear step_linear1_{nullptr}, step_linear2_{nullptr};
  std::vector<std::pair<ResidualBlock, ResidualBlock>> down_res_, up_res_;
  std::vector<torch::nn::Conv1d> downsample_;
  std::vector<torch::nn::ConvTranspose1d> upsample_;
  ResidualBlock mid0_{nullptr}, mid1_{nullptr};
  torch::nn::Conv1d final_conv0_{nullptr}, final_out_{nullptr};
  torch::nn::GroupNorm final_norm0_{nullptr};
};
TORCH_MODULE(UnetModule);

// Every parameter by name, copied to host floats.
TensorMap ExportWeights(torch::nn::Module& module);
// Copies `weights` into `module`'s parameters; throws std::invalid_argument naming a
// missing parameter or a shape that does not match.
void ImportWeights(const TensorMap& weights, torch::nn::Module& module);

}  // namespace glimpse
