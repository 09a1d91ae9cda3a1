// Random weights for the conditional U-Net of models/diffusion/unet_config.h, for any
// test that needs a TensorMap a UnetConfig accepts. UnetParameters lists every
// parameter named in that header with its LibTorch shape, written out from the header
// rather than from the code that loads it, so the two check each other.
//
// Weights and biases of convolutions and linear layers are uniform in
// +-scale / sqrt(fan_in) (scale = 1: PyTorch's default initialisation ranges);
// GroupNorm weights are 1 + U(-scale, scale) and its biases U(-scale, scale), and so
// is the cross-attention's token position embedding, U(-scale, scale).
//
//   const TensorMap weights = RandomUnetWeights(config, /*seed=*/7, /*scale=*/1.0f);
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>
#include <string>
#include <vector>

#include "models/diffusion/float_tensor.h"
#include "models/diffusion/unet_config.h"

namespace glimpse {

// A two-level network small enough for slow reference implementations.
inline UnetConfig SmallUnetConfig() {
  UnetConfig c;
  c.action_dim = 3;
  c.horizon = 8;
  c.down_dims = {8, 16};
  c.groups = 4;
  c.kernel_size = 3;
  c.step_embed_dim = 8;
  c.cond_dim = 5;
  return c;
}

// The small network with cross-attention: 2 heads of 4 and 8 channels, the observation
// as 2 tokens of width 6 (cond_dim 6, not the FiLM config's 5, so that it splits).
inline UnetConfig SmallCrossAttentionConfig() {
  UnetConfig c = SmallUnetConfig();
  c.conditioning = UnetConditioning::kCrossAttention;
  c.cond_dim = 6;
  c.attention_heads = 2;
  c.cond_tokens = 2;
  c.token_dim = 6;
  return c;
}

struct UnetParameter {
  std::string name;
  std::vector<int64_t> shape;
  int64_t fan_in = 1;  // of the layer the tensor belongs to
  bool is_norm = false;
};

inline std::vector<UnetParameter> UnetParameters(const UnetConfig& config) {
  std::vector<UnetParameter> list;
  const int64_t k = config.kernel_size, e = config.step_embed_dim;
  const bool attention = config.conditioning == UnetConditioning::kCrossAttention;
  // Conv1d [out, in, k]; a Linear is the k = 0 case, [out, in].
  auto conv = [&](const std::string& p, int64_t in, int64_t out, int64_t kernel) {
    std::vector<int64_t> shape = {out, in};
    if (kernel > 0) shape.push_back(kernel);
    const int64_t fan_in = in * std::max<int64_t>(kernel, 1);
    list.push_back({p + ".weight", shape, fan_in, false});
    list.push_back({p + ".bias", {out}, fan_in, false});
  };
  auto norm = [&](const std::string& p, int64_t channels) {
    list.push_back({p + ".weight", {channels}, 1, true});
    list.push_back({p + ".bias", {channels}, 1, true});
  };
  auto res = [&](const std::string& p, int64_t in, int64_t out) {
    conv(p + ".conv0", in, out, k);
    norm(p + ".norm0", out);
    conv(p + ".conv1", out, out, k);
    norm(p + ".norm1", out);
    if (attention) {
      conv(p + ".attention.query", out, out, 0);
      conv(p + ".attention.key", config.token_dim, out, 0);
      conv(p + ".attention.value", config.token_dim, out, 0);
      conv(p + ".attention.out", out, out, 0);
    } else {
      conv(p + ".film", e + config.cond_dim, 2 * out, 0);
    }
    if (in != out) conv(p + ".residual", in, out, 1);
  };
  conv("step_encoder.linear1", e, 4 * e, 0);
  conv("step_encoder.linear2", 4 * e, e, 0);
  if (attention) {
    conv("tokens.step", e, config.token_dim, 0);
    if (config.cond_dim > 0) {
      conv("tokens.obs", config.cond_dim / config.cond_tokens, config.token_dim, 0);
      list.push_back({"tokens.position", {config.cond_tokens, config.token_dim}, 1, false});
    }
  }
  const std::vector<int>& d = config.down_dims;
  const int levels = static_cast<int>(d.size());
  for (int i = 0; i < levels; ++i) {
    const std::string p = "down." + std::to_string(i);
    res(p + ".res.0", i == 0 ? config.action_dim : d[i - 1], d[i]);
    res(p + ".res.1", d[i], d[i]);
    if (i < levels - 1) conv(p + ".downsample", d[i], d[i], 3);
  }
  res("mid.0", d.back(), d.back());
  res("mid.1", d.back(), d.back());
  for (int ind = 0; ind < levels - 1; ++ind) {
    const int i = levels - 2 - ind;
    const std::string p = "up." + std::to_string(ind);
    res(p + ".res.0", 2 * d[i + 1], d[i]);
    res(p + ".res.1", d[i], d[i]);
    // ConvTranspose1d [in, out, 4]; PyTorch's fan_in is its dimension 1 times k.
    list.push_back({p + ".upsample.weight", {d[i], d[i], 4}, 4 * d[i], false});
    list.push_back({p + ".upsample.bias", {d[i]}, 4 * d[i], false});
  }
  conv("final.conv0", d[0], d[0], k);
  norm("final.norm0", d[0]);
  conv("final.out", d[0], config.action_dim, 1);
  return list;
}

inline TensorMap RandomUnetWeights(const UnetConfig& config, uint32_t seed, float scale) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> uniform(-1.0f, 1.0f);
  TensorMap weights;
  for (const UnetParameter& p : UnetParameters(config)) {
    FloatTensor& t = weights[p.name];
    t.shape = p.shape;
    t.values.resize(t.numel());
    const bool is_gain = p.is_norm && p.name.ends_with(".weight");
    const float range =
        p.is_norm ? scale : scale / std::sqrt(static_cast<float>(p.fan_in));
    for (float& v : t.values) v = (is_gain ? 1.0f : 0.0f) + range * uniform(rng);
  }
  return weights;
}

// The weights with every convolution weight (the 3-dimensional parameters: Conv1d
// [out, in, k], ConvTranspose1d [in, out, 4]) rounded to the nearest IEEE half, as
// WeightPrecision::kHalf uses them; biases and every other parameter as they are.
inline TensorMap RoundConvolutionWeightsToHalf(TensorMap weights) {
  for (auto& [name, tensor] : weights)
    if (tensor.shape.size() == 3)
      for (float& w : tensor.values) w = static_cast<float>(static_cast<_Float16>(w));
  return weights;
}

}  // namespace glimpse
