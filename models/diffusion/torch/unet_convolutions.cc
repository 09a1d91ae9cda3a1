#include "models/diffusion/torch/unet_convolutions.h"

#include <ATen/Parallel.h>

#include <algorithm>
#include <stdexcept>
#include <string>

namespace glimpse {
namespace {

using torch::autograd::AutogradContext;
using torch::autograd::variable_list;

// dW[o, c, k] = sum_{b, l} dy[b, o, l] x[b, c, l + k - kernel / 2] (x zero outside).
torch::Tensor WeightGradient(const torch::Tensor& x, const torch::Tensor& dy, int64_t kernel) {
  const int64_t batch = x.size(0), in = x.size(1), length = x.size(2), out = dy.size(1);
  const int64_t half = kernel / 2;
  // columns[(b, l), (c, k)] = x[b, c, l + k - half]
  const torch::Tensor columns = torch::constant_pad_nd(x, {half, half})
                                    .unfold(2, kernel, 1)
                                    .permute({0, 2, 1, 3})
                                    .reshape({batch * length, in * kernel});
  const torch::Tensor rows = dy.permute({1, 0, 2}).reshape({out, batch * length});
  torch::Tensor gradient = torch::empty({out, in * kernel}, x.options());
  // Two fixed halves of the columns, one a thread where there are two: the same two
  // products whatever the thread count, so the same bits.
  constexpr int64_t kParts = 2;
  const int64_t width = in * kernel, part = (width + kParts - 1) / kParts;
  at::parallel_for(0, kParts, 1, [&](int64_t begin, int64_t end) {
    for (int64_t i = begin; i < end; ++i) {
      const int64_t lo = i * part, n = std::min(width, lo + part) - lo;  // > 0: width >= 3
      torch::Tensor slice = gradient.narrow(1, lo, n);
      torch::mm_out(slice, rows, columns.narrow(1, lo, n));
    }
  });
  return gradient.view({out, in, kernel});
}

class SameConv1dFunction : public torch::autograd::Function<SameConv1dFunction> {
 public:
  static torch::Tensor forward(AutogradContext* ctx, const torch::Tensor& x,
                               const torch::Tensor& weight, const torch::Tensor& bias) {
    ctx->save_for_backward({x, weight});
    return torch::conv1d(x, weight, bias, /*stride=*/1, /*padding=*/weight.size(2) / 2);
  }

  static variable_list backward(AutogradContext* ctx, variable_list grad_outputs) {
    const variable_list saved = ctx->get_saved_variables();
    const torch::Tensor& x = saved[0];
    const torch::Tensor& weight = saved[1];
    const torch::Tensor dy = grad_outputs[0].contiguous();
    const int64_t kernel = weight.size(2);
    torch::Tensor dx, dw, db;
    if (ctx->needs_input_grad(0)) {
      dx = std::get<0>(at::convolution_backward(
          dy, x, weight, c10::nullopt, /*stride=*/{1}, /*padding=*/{kernel / 2},
          /*dilation=*/{1}, /*transposed=*/false, /*output_padding=*/{0}, /*groups=*/1,
          {true, false, false}));
    }
    if (ctx->needs_input_grad(1)) dw = WeightGradient(x, dy, kernel);
    if (ctx->needs_input_grad(2)) db = dy.sum(at::IntArrayRef{0, 2});
    return {dx, dw, db};
  }
};

[[noreturn]] void Refuse(const std::string& what) { throw std::invalid_argument(what); }

}  // namespace

torch::Tensor SameConv1d(torch::nn::Conv1d& conv, const torch::Tensor& x) {
  const auto& o = conv->options;
  const int64_t kernel = o.kernel_size()->front();
  const auto* padding = c10::get_if<torch::ExpandingArray<1>>(&o.padding());
  if (o.stride()->front() != 1 || o.dilation()->front() != 1 || o.groups() != 1 ||
      !padding || (*padding)->front() != kernel / 2 || kernel % 2 == 0 || !o.bias() ||
      !c10::holds_alternative<torch::enumtype::kZeros>(o.padding_mode()))
    Refuse("SameConv1d: the convolution must be same-padded (odd kernel, padding kernel / 2, "
           "zeros), stride 1, dilation 1, one group, with a bias");
  if (kernel == 1 || x.size(2) > kGemmWeightGradientMaxLength) return conv(x);
  return SameConv1dFunction::apply(x, conv->weight, conv->bias);
}

torch::Tensor Upsample2x(torch::nn::ConvTranspose1d& up, const torch::Tensor& x) {
  const auto& o = up->options;
  const auto* padding = c10::get_if<torch::ExpandingArray<1>>(&o.padding());
  if (o.kernel_size()->front() != 4 || o.stride()->front() != 2 || !padding ||
      (*padding)->front() != 1 || o.output_padding()->front() != 0 ||
      o.dilation()->front() != 1 || o.groups() != 1 || !o.bias())
    Refuse("Upsample2x: the transposed convolution must have kernel 4, stride 2, padding 1, "
           "no output padding, dilation 1, one group, and a bias");
  const torch::Tensor w = up->weight.transpose(0, 1);  // [out, in, 4]
  // Output 2m + parity gathers inputs m - 1, m (even) or m, m + 1 (odd).
  const torch::Tensor even_taps = torch::stack({w.select(2, 3), w.select(2, 1)}, 2);
  const torch::Tensor odd_taps = torch::stack({w.select(2, 2), w.select(2, 0)}, 2);
  const torch::Tensor even = torch::conv1d(torch::constant_pad_nd(x, {1, 0}), even_taps, up->bias);
  const torch::Tensor odd = torch::conv1d(torch::constant_pad_nd(x, {0, 1}), odd_taps, up->bias);
  return torch::stack({even, odd}, 3).view({x.size(0), w.size(0), 2 * x.size(2)});
}

}  // namespace glimpse
