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
// Parameter names (what the model file stores), with P a block prefix such as
// "down.0.res.1", "mid.0" or "up.1.res.0":
//   step_encoder.linear1.{weight,bias}  step_encoder.linear2.{weight,bias}
//   P.conv0.{weight,bias} P.norm0.{weight,bias} P.conv1.{weight,bias}
//   P.norm1.{weight,bias} P.film.{weight,bias} [P.residual.{weight,bias}]
//   down.i.downsample.{weight,bias}  up.i.upsample.{weight,bias}
//   final.conv0.{weight,bias} final.norm0.{weight,bias} final.out.{weight,bias}
// Weights keep LibTorch's layouts: Conv1d [out, in, k], ConvTranspose1d [in, out, k],
// Linear [out, in]; FiLM rows 0..b-1 are the scale, b..2b-1 the bias.
#pragma once

#include <string>
#include <vector>

namespace glimpse {

struct UnetConfig {
  int action_dim = 3;           // channels of x
  int horizon = 16;             // length of x; must be divisible by 2^(levels-1)
  int cond_dim = 0;             // length of the observation conditioning vector
  std::vector<int> down_dims = {64, 128, 256};
  int kernel_size = 5;          // odd
  int groups = 8;               // GroupNorm groups; divides every down_dims entry
  int step_embed_dim = 128;     // even

  // Names the first violated constraint.
  bool IsValid(std::string* why) const;
  bool operator==(const UnetConfig&) const = default;
};

}  // namespace glimpse
