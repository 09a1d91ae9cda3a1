#include "models/diffusion/unet_config.h"

namespace glimpse {

const char* UnetConditioningName(UnetConditioning conditioning) {
  switch (conditioning) {
    case UnetConditioning::kFilm:
      return "film";
    case UnetConditioning::kCrossAttention:
      return "cross_attention";
  }
  return "unknown";
}

bool ParseUnetConditioning(const std::string& name, UnetConditioning* conditioning) {
  for (UnetConditioning c : {UnetConditioning::kFilm, UnetConditioning::kCrossAttention}) {
    if (name == UnetConditioningName(c)) {
      *conditioning = c;
      return true;
    }
  }
  return false;
}

bool UnetConfig::IsValid(std::string* why) const {
  auto fail = [&](const std::string& message) {
    if (why) *why = message;
    return false;
  };
  if (action_dim < 1) return fail("action_dim = " + std::to_string(action_dim) + "; must be >= 1");
  if (cond_dim < 0) return fail("cond_dim = " + std::to_string(cond_dim) + "; must be >= 0");
  if (down_dims.empty()) return fail("down_dims is empty");
  // Each level halves the horizon: more than 20 would need one of over 2^20 actions
  // (and 1 << 31 and beyond is not an int).
  if (down_dims.size() > 20)
    return fail("down_dims has " + std::to_string(down_dims.size()) + " levels; at most 20");
  if (groups < 1) return fail("groups = " + std::to_string(groups) + "; must be >= 1");
  // Sizes a network on this machine can hold: a 10^5-channel level asked LibTorch for
  // half a terabyte, and its error was a 4 KB stack trace naming no option.
  for (int d : down_dims)
    if (d > kMaxChannels)
      return fail("down_dims entry " + std::to_string(d) + "; at most " +
                  std::to_string(kMaxChannels));
  if (kernel_size > kMaxKernelSize)
    return fail("kernel_size = " + std::to_string(kernel_size) + "; at most " +
                std::to_string(kMaxKernelSize));
  for (int d : down_dims) {
    if (d < 1 || d % groups != 0)
      return fail("down_dims entry " + std::to_string(d) + " is not a positive multiple of groups = " +
                  std::to_string(groups));
  }
  if (kernel_size < 1 || kernel_size % 2 == 0)
    return fail("kernel_size = " + std::to_string(kernel_size) + "; must be odd and positive");
  if (step_embed_dim < 4 || step_embed_dim % 2 != 0)
    return fail("step_embed_dim = " + std::to_string(step_embed_dim) + "; must be even and >= 4");
  // Plans are a few dozen actions (Chi et al.: 16); a horizon of a million asked for
  // gigabytes of buffers and minutes a decision before anything said why.
  if (horizon > kMaxHorizon)
    return fail("horizon = " + std::to_string(horizon) + "; at most " +
                std::to_string(kMaxHorizon));
  const int factor = 1 << (down_dims.size() - 1);
  if (horizon < factor || horizon % factor != 0)
    return fail("horizon = " + std::to_string(horizon) + "; must be a multiple of " +
                std::to_string(factor) + " for " + std::to_string(down_dims.size()) + " levels");
  if (conditioning != UnetConditioning::kCrossAttention) return true;
  if (attention_heads < 1)
    return fail("attention_heads = " + std::to_string(attention_heads) + "; must be >= 1");
  for (int d : down_dims) {
    if (d % attention_heads != 0)
      return fail("down_dims entry " + std::to_string(d) + " is not a multiple of attention_heads = " +
                  std::to_string(attention_heads) + " (each head takes an equal share of channels)");
  }
  if (token_dim < 1 || token_dim > kMaxChannels)
    return fail("token_dim = " + std::to_string(token_dim) + "; must be in [1, " +
                std::to_string(kMaxChannels) + "]");
  if (cond_dim == 0 && cond_tokens != 0)
    return fail("cond_tokens = " + std::to_string(cond_tokens) + "; must be 0 when cond_dim = 0");
  if (cond_dim > 0 && (cond_tokens < 1 || cond_dim % cond_tokens != 0))
    return fail("cond_tokens = " + std::to_string(cond_tokens) + "; must be >= 1 and divide cond_dim = " +
                std::to_string(cond_dim) + " (one token per equal chunk of the observation)");
  return true;
}

}  // namespace glimpse
