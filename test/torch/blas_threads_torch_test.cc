#include "models/diffusion/torch/blas_threads.h"

#include <gtest/gtest.h>
#include <torch/torch.h>

#include <stdexcept>

namespace glimpse {
namespace {

// scripts/setup.sh points libblas.so.3 at OpenBLAS; elsewhere there is nothing to set.
TEST(BlasThreads, SetsOpenBlasPoolAndProductsStayRightAtEitherSize) {
  const int original = OpenBlasThreads();
  if (original == 0) GTEST_SKIP() << "libblas.so.3 is not OpenBLAS (scripts/setup.sh sets it)";
  torch::manual_seed(7);
  // Large enough that OpenBLAS splits it across its threads.
  const torch::Tensor a = torch::randn({600, 700}), b = torch::randn({700, 500});
  const torch::Tensor exact = torch::mm(a.to(torch::kDouble), b.to(torch::kDouble));
  for (int threads : {2, 1}) {
    ASSERT_EQ(SetOpenBlasThreads(threads), threads);
    EXPECT_EQ(OpenBlasThreads(), threads);
    // Float rounding over 700 terms of size ~1: the pooled and the single-threaded
    // products round differently (blas_threads.h) but both stay this close.
    const double error = (torch::mm(a, b).to(torch::kDouble) - exact).abs().max().item<double>();
    EXPECT_LT(error, 5e-4) << threads << " threads";
  }
  SetOpenBlasThreads(original);
}

TEST(BlasThreads, RefusesFewerThanOneThread) {
  EXPECT_THROW(SetOpenBlasThreads(0), std::invalid_argument);
}

}  // namespace
}  // namespace glimpse
