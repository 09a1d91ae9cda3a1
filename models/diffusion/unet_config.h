// The shape of the conditional 1-D U-Net of Chi et al.'s Diffusion Policy, shared by
// the LibTorch module that trains it and the Eigen forward pass that runs it.
//
// The network maps a noisy action sequence x (horizon x action_dim), a diffusion step
// t in [0, 100) and a conditioning vector (the encoded observations) to the predicted
// noise, of x's shape. Layout, with d = down_dims and c = [step embedding, obs]:
//   step:  sinusoidal(t, step_embed_dim) -> Linear(4e) -> Mish -> Linear(e)
//   down:  for each level i: Res(d[i-1] -> d[i]), Res(d[i] -> d[i]), skip, and a
//          stride-2 Conv1d(k=3) except at the last level
//   mid:   Res(d[-1] -> d[-1]) twice
//   up:    for each level i = L-2 .. 0: concat the skip of level i+1, Res(2 d[i+1] ->
//          d[i]), Res(d[i] -> d[i]), ConvTranspose1d(k=4, stride 2)
//   final: Conv1d(k) + GroupNorm + Mish, then Conv1d(d[0] -> action_dim, k=1)
// Res(a -> b): Conv1dBlock(a->b), FiLM (scale, bias) = Linear(Mish(c)) applied per
// channel, Conv1dBlock(b->b), plus a 1x1 convolution of the input when a != b.
// Conv1dBlock: Conv1d(kernel, same padding) -> GroupNorm(groups) -> Mish.
//
// With conditioning = kCrossAttention, c enters as n + 1 memory tokens of width
// T = token_dim instead, computed once per forward (n = cond_tokens; obs split into n
// equal chunks o_1..o_n, one an observation frame by default):
//   m_0 = W_s s(t) + b_s,   m_k = W_obs o_k + b_obs + pos_k   (k = 1..n)
// where s(t) is the step encoder's output (no Mish) and pos_k row k - 1 of the learned
// tokens.position; and Res(a -> b) replaces FiLM by
// h <- h + Attention(h, m) after Conv1dBlock(a->b), each position's channels h_l a
// query, H = attention_heads heads of d_h = b / H channels:
//   q = W_q h_l + b_q,  k_j = W_k m_j + b_k,  v_j = W_v m_j + b_v          (width b)
//   per head: w_j = softmax_j(q^h . k_j^h / sqrt(d_h)),  o^h = sum_j w_j v_j^h
//   Attention(h, m)_l = W_out [o^1 .. o^H] + b_out
// This is torch::nn::MultiheadAttention(b, H, kdim = vdim = T) without dropout. The
// network keeps the four projections as its own Linear layers because that module
// names its weights by a coincidence of widths: in_proj_weight [3b, b] when T == b
// (as at the default's first level, 64 == 64), q/k/v_proj_weight otherwise.
//
// Parameter names (what the model file stores), with P a block prefix such as
// "down.0.res.1", "mid.0" or "up.1.res.0":
//   step_encoder.linear1.{weight,bias}  step_encoder.linear2.{weight,bias}
//   P.conv0.{weight,bias} P.norm0.{weight,bias} P.conv1.{weight,bias}
//   P.norm1.{weight,bias} P.film.{weight,bias} [P.residual.{weight,bias}]
//   down.i.downsample.{weight,bias}  up.i.upsample.{weight,bias}
//   final.conv0.{weight,bias} final.norm0.{weight,bias} final.out.{weight,bias}
// Cross-attention has no P.film; it has instead, b the block's output width,
//   P.attention.query.{weight [b, b], bias [b]}  P.attention.key.{weight [b, T], bias}
//   P.attention.value.{weight [b, T], bias}      P.attention.out.{weight [b, b], bias}
//   tokens.step.{weight [T, e], bias [T]}
//   tokens.obs.{weight [T, cond_dim / n], bias [T]}  tokens.position [n, T]
// (tokens.obs and tokens.position only when cond_dim > 0). In torch's
// MultiheadAttention terms: q/k/v_proj_weight = query/key/value.weight, in_proj_bias =
// [query.bias, key.bias, value.bias], out_proj = out.
// Weights keep LibTorch's layouts: Conv1d [out, in, k], ConvTranspose1d [in, out, k],
// Linear [out, in]; FiLM rows 0..b-1 are the scale, b..2b-1 the bias.
#pragma once

#include <string>
#include <vector>

namespace glimpse {

// How the conditioning c reaches the residual blocks.
enum class UnetConditioning {
  kFilm,            // a per-channel scale and bias from Linear(Mish(c)) (Chi et al.)
  kCrossAttention,  // attention of every position to memory tokens made from c
};

// "film", "cross_attention": the names the model file and the command line use.
const char* UnetConditioningName(UnetConditioning conditioning);
// The conditioning called `name`; false for an unknown name.
bool ParseUnetConditioning(const std::string& name, UnetConditioning* conditioning);

struct UnetConfig {
  static constexpr int kMaxHorizon = 1024;
  static constexpr int kMaxChannels = 8192;   // per down_dims entry, and token_dim
  static constexpr int kMaxKernelSize = 63;
  int action_dim = 3;           // channels of x
  int horizon = 16;             // length of x; divisible by 2^(levels-1), <= kMaxHorizon
  int cond_dim = 0;             // length of the observation conditioning vector
  std::vector<int> down_dims = {64, 128, 256};
  int kernel_size = 5;          // odd
  int groups = 8;               // GroupNorm groups; divides every down_dims entry
  int step_embed_dim = 128;     // even
  UnetConditioning conditioning = UnetConditioning::kFilm;
  // Cross-attention only (FiLM ignores them):
  int attention_heads = 4;      // divides every down_dims entry
  // Memory tokens the observation is split into, equal chunks: divides cond_dim (0 when
  // cond_dim is 0). 0 otherwise means "one a frame", which the trainer resolves to
  // the encoder's observation_steps; a network needs it resolved.
  int cond_tokens = 0;
  int token_dim = 64;           // width T of the memory tokens

  // Names the first violated constraint.
  bool IsValid(std::string* why) const;
  bool operator==(const UnetConfig&) const = default;
};

}  // namespace glimpse
