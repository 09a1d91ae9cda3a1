#include "models/diffusion/torch/unet_module.h"

#include <cmath>
#include <stdexcept>

#include "models/diffusion/torch/unet_convolutions.h"

namespace glimpse {
namespace {

namespace nn = torch::nn;

nn::Conv1d SameConv(int in, int out, int kernel) {
  return nn::Conv1d(nn::Conv1dOptions(in, out, kernel).padding(kernel / 2));
}

torch::Tensor Mish(const torch::Tensor& x) { return x * torch::tanh(torch::softplus(x)); }

std::string ShapeText(c10::IntArrayRef shape) {
  std::string s = "[";
  for (size_t i = 0; i < shape.size(); ++i) s += (i ? ", " : "") + std::to_string(shape[i]);
  return s + "]";
}

}  // namespace

CrossAttentionImpl::CrossAttentionImpl(int channels, int token_dim, int heads)
    : heads_(heads) {
  query_ = register_module("query", nn::Linear(channels, channels));
  key_ = register_module("key", nn::Linear(token_dim, channels));
  value_ = register_module("value", nn::Linear(token_dim, channels));
  out_ = register_module("out", nn::Linear(channels, channels));
  // MultiheadAttention's initialisation: Xavier-uniform projections, zero biases.
  torch::NoGradGuard no_grad;
  for (nn::Linear* l : {&query_, &key_, &value_}) {
    nn::init::xavier_uniform_((*l)->weight);
    nn::init::zeros_((*l)->bias);
  }
  nn::init::zeros_(out_->bias);
}

torch::Tensor CrossAttentionImpl::forward(const torch::Tensor& h, const torch::Tensor& memory) {
  const int64_t batch = h.size(0), channels = h.size(1), length = h.size(2);
  const int64_t tokens = memory.size(1), head_dim = channels / heads_;
  // Broadcast products over [B, length, heads, tokens, head_dim] rather than matmul
  // over B x heads matrices of a few tokens: with 3 tokens the batched matmul's
  // per-matrix calls, not the arithmetic, dominated a training step.
  const torch::Tensor q =
      query_(h.transpose(1, 2)).view({batch, length, heads_, 1, head_dim});
  const torch::Tensor k =
      key_(memory).view({batch, tokens, heads_, head_dim}).transpose(1, 2).unsqueeze(1);
  const torch::Tensor v =
      value_(memory).view({batch, tokens, heads_, head_dim}).transpose(1, 2).unsqueeze(1);
  const torch::Tensor w = torch::softmax(
      (q * k).sum(-1) / std::sqrt(static_cast<double>(head_dim)), -1);  // [B, L, heads, tokens]
  const torch::Tensor o = (w.unsqueeze(-1) * v).sum(3).reshape({batch, length, channels});
  return out_(o).transpose(1, 2);
}

ResidualBlockImpl::ResidualBlockImpl(const UnetConfig& config, int in, int out) : out_(out) {
  const int kernel = config.kernel_size, groups = config.groups;
  conv0_ = register_module("conv0", SameConv(in, out, kernel));
  norm0_ = register_module("norm0", nn::GroupNorm(groups, out));
  conv1_ = register_module("conv1", SameConv(out, out, kernel));
  norm1_ = register_module("norm1", nn::GroupNorm(groups, out));
  if (config.conditioning == UnetConditioning::kCrossAttention) {
    attention_ = register_module(
        "attention", CrossAttention(out, config.token_dim, config.attention_heads));
  } else {
    film_ = register_module("film",
                            nn::Linear(config.step_embed_dim + config.cond_dim, 2 * out));
  }
  if (in != out) residual_ = register_module("residual", nn::Conv1d(in, out, 1));
}

torch::Tensor ResidualBlockImpl::forward(const torch::Tensor& x, const torch::Tensor& cond) {
  torch::Tensor h = Mish(norm0_(SameConv1d(conv0_, x)));
  if (attention_) {
    h = h + attention_(h, cond);
    h = Mish(norm1_(SameConv1d(conv1_, h)));
    return h + (residual_ ? residual_(x) : x);
  }
  const torch::Tensor film = film_(Mish(cond));  // [B, 2 out]
  const torch::Tensor scale = film.slice(1, 0, out_).unsqueeze(-1);
  const torch::Tensor bias = film.slice(1, out_, 2 * out_).unsqueeze(-1);
  h = Mish(norm1_(SameConv1d(conv1_, scale * h + bias)));
  return h + (residual_ ? residual_(x) : x);
}

UnetModuleImpl::UnetModuleImpl(const UnetConfig& config) : config_(config) {
  std::string why;
  if (!config.IsValid(&why)) throw std::invalid_argument("UnetConfig: " + why);
  const int e = config.step_embed_dim, k = config.kernel_size, g = config.groups;
  const std::vector<int>& d = config.down_dims;
  const int levels = static_cast<int>(d.size());
  auto block = [&](int in, int out) { return ResidualBlock(config, in, out); };

  auto step_encoder = register_module("step_encoder", std::make_shared<nn::Module>());
  step_linear1_ = step_encoder->register_module("linear1", nn::Linear(e, 4 * e));
  step_linear2_ = step_encoder->register_module("linear2", nn::Linear(4 * e, e));
  if (config.conditioning == UnetConditioning::kCrossAttention) {
    // Registered here, so a FiLM network draws its initial weights as it always has.
    auto tokens = register_module("tokens", std::make_shared<nn::Module>());
    token_step_ = tokens->register_module("step", nn::Linear(e, config.token_dim));
    if (config.cond_dim > 0) {
      token_obs_ = tokens->register_module(
          "obs", nn::Linear(config.cond_dim / config.cond_tokens, config.token_dim));
      // A transformer's learned position embedding: small, so tokens start apart by
      // their content.
      token_position_ = tokens->register_parameter(
          "position", 0.02 * torch::randn({config.cond_tokens, config.token_dim}));
    }
  }

  auto down = register_module("down", std::make_shared<nn::Module>());
  for (int i = 0; i < levels; ++i) {
    auto level = down->register_module(std::to_string(i), std::make_shared<nn::Module>());
    auto res = level->register_module("res", std::make_shared<nn::Module>());
    const int in = i == 0 ? config.action_dim : d[i - 1];
    down_res_.emplace_back(res->register_module("0", block(in, d[i])),
                           res->register_module("1", block(d[i], d[i])));
    if (i < levels - 1)
      downsample_.push_back(level->register_module(
          "downsample", nn::Conv1d(nn::Conv1dOptions(d[i], d[i], 3).stride(2).padding(1))));
  }
  auto mid = register_module("mid", std::make_shared<nn::Module>());
  mid0_ = mid->register_module("0", block(d.back(), d.back()));
  mid1_ = mid->register_module("1", block(d.back(), d.back()));

  auto up = register_module("up", std::make_shared<nn::Module>());
  for (int ind = 0; ind < levels - 1; ++ind) {
    const int i = levels - 2 - ind;  // output level
    auto level = up->register_module(std::to_string(ind), std::make_shared<nn::Module>());
    auto res = level->register_module("res", std::make_shared<nn::Module>());
    up_res_.emplace_back(res->register_module("0", block(2 * d[i + 1], d[i])),
                         res->register_module("1", block(d[i], d[i])));
    upsample_.push_back(level->register_module(
        "upsample",
        nn::ConvTranspose1d(nn::ConvTranspose1dOptions(d[i], d[i], 4).stride(2).padding(1))));
  }
  auto final = register_module("final", std::make_shared<nn::Module>());
  final_conv0_ = final->register_module("conv0", SameConv(d[0], d[0], k));
  final_norm0_ = final->register_module("norm0", nn::GroupNorm(g, d[0]));
  final_out_ = final->register_module("out", nn::Conv1d(d[0], config.action_dim, 1));
}

torch::Tensor UnetModuleImpl::StepFeature(const torch::Tensor& steps) {
  const int half = config_.step_embed_dim / 2;
  const double scale = std::log(10000.0) / (half - 1);
  const torch::Tensor freqs =
      torch::exp(torch::arange(half, torch::kFloat32) * static_cast<float>(-scale));
  const torch::Tensor arg = steps.to(torch::kFloat32).unsqueeze(1) * freqs.unsqueeze(0);
  const torch::Tensor emb = torch::cat({torch::sin(arg), torch::cos(arg)}, 1);
  return step_linear2_(Mish(step_linear1_(emb)));
}

torch::Tensor UnetModuleImpl::Memory(const torch::Tensor& step_feature,
                                     const torch::Tensor& cond) {
  const torch::Tensor step = token_step_(step_feature).unsqueeze(1);  // [B, 1, T]
  if (!token_obs_) return step;
  const int n = config_.cond_tokens;
  const torch::Tensor chunks = cond.reshape({cond.size(0), n, config_.cond_dim / n});
  return torch::cat({step, token_obs_(chunks) + token_position_}, 1);
}

torch::Tensor UnetModuleImpl::forward(const torch::Tensor& x, const torch::Tensor& steps,
                                      const torch::Tensor& cond) {
  const torch::Tensor c = config_.conditioning == UnetConditioning::kCrossAttention
                              ? Memory(StepFeature(steps), cond)
                              : torch::cat({StepFeature(steps), cond}, 1);
  torch::Tensor h = x.transpose(1, 2);  // [B, channels, horizon]
  std::vector<torch::Tensor> skips;
  for (size_t i = 0; i < down_res_.size(); ++i) {
    h = down_res_[i].second(down_res_[i].first(h, c), c);
    skips.push_back(h);
    if (i < downsample_.size()) h = downsample_[i](h);
  }
  h = mid1_(mid0_(h, c), c);
  for (size_t ind = 0; ind < up_res_.size(); ++ind) {
    h = torch::cat({h, skips.back()}, 1);
    skips.pop_back();
    h = up_res_[ind].second(up_res_[ind].first(h, c), c);
    h = Upsample2x(upsample_[ind], h);
  }
  h = final_out_(Mish(final_norm0_(SameConv1d(final_conv0_, h))));
  return h.transpose(1, 2);
}

TensorMap ExportWeights(torch::nn::Module& module) {
  torch::NoGradGuard no_grad;
  TensorMap out;
  for (const auto& item : module.named_parameters()) {
    const torch::Tensor t = item.value().detach().to(torch::kCPU, torch::kFloat32).contiguous();
    FloatTensor f;
    f.shape.assign(t.sizes().begin(), t.sizes().end());
    f.values.assign(t.data_ptr<float>(), t.data_ptr<float>() + t.numel());
    out.emplace(item.key(), std::move(f));
  }
  return out;
}

void ImportWeights(const TensorMap& weights, torch::nn::Module& module) {
  torch::NoGradGuard no_grad;
  for (auto& item : module.named_parameters()) {
    const auto it = weights.find(item.key());
    if (it == weights.end())
      throw std::invalid_argument("weights: no parameter " + item.key());
    torch::Tensor& p = item.value();
    const std::vector<int64_t> expected(p.sizes().begin(), p.sizes().end());
    if (it->second.shape != expected)
      throw std::invalid_argument("weights: parameter " + item.key() + " has shape " +
                                  ShapeText(it->second.shape) + "; the network needs " +
                                  ShapeText(p.sizes()));
    p.copy_(torch::from_blob(const_cast<float*>(it->second.values.data()), p.sizes(),
                             torch::kFloat32));
  }
}

}  // namespace glimpse
