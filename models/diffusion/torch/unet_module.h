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

// Multi-head attention of every position of h to memory tokens (unet_config.h's
// Attention(h, m)); torch::nn::MultiheadAttention(channels, heads, kdim = vdim =
// token_dim) with its projections as the Linear layers query, key, value and out.
class CrossAttentionImpl : public torch::nn::Module {
 public:
  CrossAttentionImpl(int channels, int token_dim, int heads);
  // h [B, channels, length] (the convolutions' layout), memory [B, tokens, token_dim];
  // returns [B, channels, length].
  torch::Tensor forward(const torch::Tensor& h, const torch::Tensor& memory);

 private:
  int heads_;
  torch::nn::Linear query_{nullptr}, key_{nullptr}, value_{nullptr}, out_{nullptr};
};
TORCH_MODULE(CrossAttention);

class ResidualBlockImpl : public torch::nn::Module {
 public:
  ResidualBlockImpl(const UnetConfig& config, int in, int out);
  // cond: c = [s(t), obs] [B, step_embed_dim + cond_dim] for FiLM, the memory tokens
  // [B, tokens, token_dim] for cross-attention.
  torch::Tensor forward(const torch::Tensor& x, const torch::Tensor& cond);

 private:
  int out_;
  torch::nn::Conv1d conv0_{nullptr}, conv1_{nullptr}, residual_{nullptr};
  torch::nn::GroupNorm norm0_{nullptr}, norm1_{nullptr};
  torch::nn::Linear film_{nullptr};      // FiLM only
  CrossAttention attention_{nullptr};   // cross-attention only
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
  // The memory tokens [B, 1 + cond_tokens, token_dim] (cross-attention).
  torch::Tensor Memory(const torch::Tensor& step_feature, const torch::Tensor& cond);

  UnetConfig config_;
  torch::nn::Linear step_linear1_{nullptr}, step_linear2_{nullptr};
  torch::nn::Linear token_step_{nullptr}, token_obs_{nullptr};  // cross-attention only
  torch::Tensor token_position_;                                 // [cond_tokens, token_dim]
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
