// A named bag of float32 tensors: the weights of a network, in LibTorch's layouts,
// without depending on LibTorch.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

namespace glimpse {

struct FloatTensor {
  std::vector<int64_t> shape;
  std::vector<float> values;  // row-major (C order), as torch::Tensor::contiguous()

  int64_t numel() const {
    int64_t n = 1;
    for (int64_t d : shape) n *= d;
    return n;
  }
};

using TensorMap = std::map<std::string, FloatTensor>;

}  // namespace glimpse
