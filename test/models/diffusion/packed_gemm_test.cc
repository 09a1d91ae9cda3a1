// Tests for models/diffusion/packed_gemm.h: convolutions and transposed convolutions with
// hand-computed outputs, the padding of a window never read (NaN there would show), and
// the tiled kernel against a plain triple loop on shapes that leave partial tiles.
#include "models/diffusion/packed_gemm.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>
#include <span>
#include <vector>

namespace glimpse::internal {
namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
// Float sums of up to a few hundred products of values in [-1, 1], against double.
constexpr double kGemmTolerance = 1e-5;

TEST(PackedGemmTest, ConvWithKnownKernel) {
  // One channel, kernel [1, 2, 3], bias 0.5, x = [1, 2, 3, 4] with zero padding 1:
  // y[l] = 0.5 + x[l - 1] + 2 x[l] + 3 x[l + 1]. The NaNs beside x stand where the
  // padding is: a window that read them would return NaN.
  const PackedGemm conv = PackConv1d({{1.0f, 2.0f, 3.0f}}, {{0.5f}}, 1, 3);
  const std::vector<float> x = {kNaN, 1, 2, 3, 4, kNaN};
  std::vector<float> y(4);
  conv.ApplyWindow(x.data() + 1, {.channels = 1, .stride = 1, .pad = 1, .length = 4}, 4,
                   y.data(), 1);
  EXPECT_THAT(y, ::testing::ElementsAre(8.5f, 14.5f, 20.5f, 11.5f));
  // Stride 2 (the downsample): y[l] = 0.5 + x[2l - 1] + 2 x[2l] + 3 x[2l + 1].
  std::vector<float> down(2);
  conv.ApplyWindow(x.data() + 1, {.channels = 1, .stride = 2, .pad = 1, .length = 4}, 2,
                   down.data(), 1);
  EXPECT_THAT(down, ::testing::ElementsAre(8.5f, 20.5f));
  // Kernel 5 on length 2 (padding 2): every output has taps on both sides outside x.
  const PackedGemm wide = PackConv1d({{1.0f, 2.0f, 3.0f, 4.0f, 5.0f}}, {{0.0f}}, 1, 5);
  const std::vector<float> x2 = {kNaN, kNaN, 1, 10, kNaN, kNaN};
  std::vector<float> y2(2);
  wide.ApplyWindow(x2.data() + 2, {.channels = 1, .stride = 1, .pad = 2, .length = 2}, 2,
                   y2.data(), 1);
  EXPECT_THAT(y2, ::testing::ElementsAre(3 + 40, 2 + 30));  // taps 2, 3 | 1, 2
}

TEST(PackedGemmTest, ApplyWithChannelsAndPartialPanel) {
  // Two channels in, two out, kernel 2 (w[o, i, j]), no padding: y[l, o] = b[o] +
  // sum_{i,j} w[o, i, j] x[l + j, i]; x rows (1, 2), (10, 20), (100, 200).
  const std::vector<float> w = {
      1, 2, 3, 4,   // o = 0: w[0, 0, :] = (1, 2), w[0, 1, :] = (3, 4)
      0, 1, 0, 0};  // o = 1: picks x[l + 1, 0]
  const PackedGemm mix = PackConv1d(w, {{0.0f, 1.0f}}, 2, 2);
  const std::vector<float> x = {1, 2, 10, 20, 100, 200};
  std::vector<float> y(4);
  mix.Apply(x.data(), 2, 2, y.data(), 2);
  // l = 0: 1*1 + 2*10 + 3*2 + 4*20 = 107; l = 1: 10 + 200 + 60 + 800 = 1070.
  EXPECT_THAT(y, ::testing::ElementsAre(107, 11, 1070, 101));
  // accumulate adds to y, and out = 20 spans a padded second panel.
  std::vector<float> wide_w(20), wide_b(20, 1.0f);
  for (int o = 0; o < 20; ++o) wide_w[o] = o;
  const PackedGemm wide = PackConv1d(wide_w, wide_b, 1, 1);
  std::vector<float> acc(40, 100.0f);
  const std::vector<float> x3 = {1, 2};
  wide.Apply(x3.data(), 1, 2, acc.data(), 20, /*accumulate=*/true);
  for (int l = 0; l < 2; ++l)
    for (int o = 0; o < 20; ++o) EXPECT_EQ(acc[l * 20 + o], 100 + 1 + o * x3[l]);
}

TEST(PackedGemmTest, UpsampleWithKnownKernel) {
  // W[0, 0, :] = [1, 2, 3, 4], x = [1, 10]; y[2 l + j - 1] += W[j] x[l]:
  // y = [2, 3 + 10, 4 + 20, 30] + 0.5. Phase 0 gives the even outputs, reading rows
  // p - 1 and p; phase 1 the odd ones, reading p and p + 1.
  const std::vector<float> w = {1, 2, 3, 4}, b = {0.5f}, x = {kNaN, 1, 10, kNaN};
  std::vector<float> y(4);
  PackUpsample(w, b, 1, 1, 0).ApplyWindow(
      x.data() + 1, {.channels = 1, .stride = 1, .pad = 1, .length = 2}, 2, y.data(), 2);
  PackUpsample(w, b, 1, 1, 1).ApplyWindow(
      x.data() + 1, {.channels = 1, .stride = 1, .pad = 0, .length = 2}, 2, y.data() + 1,
      2);
  EXPECT_THAT(y, ::testing::ElementsAre(2.5f, 13.5f, 24.5f, 30.5f));
}

TEST(PackedGemmTest, WindowMatchesPlainLoopsOnManyShapes) {
  // Lengths that leave partial row tiles, outputs that leave partial panels, strides 1
  // and 2, kernels 1 to 5: against y[l, o] = b[o] + sum over in-range taps.
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  for (int length : {1, 2, 3, 5, 7, 16})
    for (int k : {1, 3, 5})
      for (int stride : {1, 2})
        for (int out : {3, 16, 21}) {
          const int in = 3, pad = k / 2, rows = (length + stride - 1) / stride;
          std::vector<float> w(size_t(out) * in * k), b(out), x(size_t(length) * in);
          for (std::vector<float>* v : {&w, &b, &x})
            for (float& e : *v) e = u(rng);
          std::vector<float> y(size_t(rows) * out, kNaN);
          PackConv1d(w, b, in, k).ApplyWindow(
              x.data(), {.channels = in, .stride = stride, .pad = pad, .length = length},
              rows, y.data(), out);
          for (int l = 0; l < rows; ++l)
            for (int o = 0; o < out; ++o) {
              double want = b[o];
              for (int j = 0; j < k; ++j) {
                const int row = stride * l - pad + j;
                if (row < 0 || row >= length) continue;
                for (int i = 0; i < in; ++i)
                  want += double(w[(size_t(o) * in + i) * k + j]) * x[row * in + i];
              }
              EXPECT_NEAR(y[l * out + o], want, kGemmTolerance)
                  << "length " << length << " k " << k << " stride " << stride << " out "
                  << out << " l " << l << " o " << o;
            }
        }
}

TEST(PackedGemmTest, BatchGivesEverySampleItsOwnBits) {
  // Samples laid out with NaN gaps between them (a window that read past its sample
  // would return NaN): each sample's rows of a batched call equal, to the bit, those of
  // a call on that sample alone, for windows, strides, partial tiles and accumulation.
  std::mt19937 rng(4);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  // 5 samples of 5 to 7 rows reach the AVX2 kernel's 6-row tiles, whole and partial.
  const int in = 5, gap = 13;
  for (int length : {1, 3, 4, 5, 6, 7})
    for (int k : {1, 3, 5})
      for (int stride : {1, 2})
        for (int samples : {1, 2, 3, 5}) {
          const int out = 21, pad = k / 2, rows = (length + stride - 1) / stride;
          std::vector<float> w(size_t(out) * in * k), b(out);
          for (std::vector<float>* v : {&w, &b})
            for (float& e : *v) e = u(rng);
          const PackedGemm conv = PackConv1d(w, b, in, k);
          const std::ptrdiff_t xs = std::ptrdiff_t(length) * in + gap,
                               ys = std::ptrdiff_t(rows) * out + gap;
          std::vector<float> x(size_t(gap + samples * xs), kNaN);
          for (int s = 0; s < samples; ++s)
            for (int i = 0; i < length * in; ++i) x[gap + s * xs + i] = u(rng);
          std::vector<float> y(size_t(samples * ys), 0.25f), alone(y);
          const PackedGemm::Window window{in, stride, pad, length};
          for (bool accumulate : {false, true}) {
            conv.ApplyWindow(x.data() + gap, window, rows, y.data(), out, accumulate,
                             {samples, xs, ys});
            for (int s = 0; s < samples; ++s)
              conv.ApplyWindow(x.data() + gap + s * xs, window, rows, alone.data() + s * ys,
                               out, accumulate);
            for (int s = 0; s < samples; ++s)
              for (int i = 0; i < rows * out; ++i)
                ASSERT_EQ(y[s * ys + i], alone[s * ys + i])
                    << "length " << length << " k " << k << " stride " << stride
                    << " samples " << samples << " sample " << s << " entry " << i;
          }
          // The plain product over the same samples.
          const PackedGemm dense =
              PackConv1d(std::span(w).first(size_t(out) * in), b, in, 1);
          const std::ptrdiff_t zs = std::ptrdiff_t(length) * out + gap;
          std::vector<float> z(size_t(samples) * zs, 0.0f), z_alone(z);
          dense.Apply(x.data() + gap, in, length, z.data(), out, false, {samples, xs, zs});
          for (int s = 0; s < samples; ++s)
            dense.Apply(x.data() + gap + s * xs, in, length, z_alone.data() + s * zs, out);
          EXPECT_EQ(z, z_alone);
        }
}

TEST(PackedGemmTest, HalfWeightsRoundToNearestEven) {
  // One input of 1, so each output is its weight (bias 0). Half has 10 fraction bits:
  // near 1 its spacing is 2^-10, near 0.1 it is 2^-14.
  //   1 + 2^-12      -> 1            (below half a spacing)
  //   1 + 2^-11      -> 1            (a tie: to the even neighbour, 1)
  //   1 + 3 2^-11    -> 1 + 2^-9     (a tie between 1 + 2^-10, odd, and 1 + 2^-9, even)
  //   1 + 3 2^-12    -> 1 + 2^-10    (above half a spacing)
  //   0.1            -> 0.0999755859375 (binary16 0x2E66 = 1638 / 2^14)
  //   -65504         -> -65504       (the largest half, exact)
  //   1e-7           -> 2^-23 = 1.1920928955078125e-07 (a subnormal half: 2 x 2^-24)
  const std::vector<float> w = {1 + 0x1p-12f, 1 + 0x1p-11f, 1 + 3 * 0x1p-11f,
                                1 + 3 * 0x1p-12f, 0.1f, -65504.0f, 1e-7f};
  const std::vector<float> want = {1.0f, 1.0f, 1 + 0x1p-9f, 1 + 0x1p-10f,
                                   0.0999755859375f, -65504.0f, 0x1p-23f};
  const int out = static_cast<int>(w.size());
  PackedGemm gemm = PackConv1d(w, std::vector<float>(out, 0.0f), 1, 1);
  gemm.RoundToHalf();
  EXPECT_EQ(gemm.half_panels.empty(), !CpuHasHalfKernel());
  EXPECT_EQ(gemm.panels.empty(), CpuHasHalfKernel());  // half the bytes, where it can
  const float one = 1.0f;
  std::vector<float> y(out);
  gemm.Apply(&one, 1, 1, y.data(), out);
  EXPECT_EQ(y, want);
  gemm.RoundToHalf();  // a second rounding changes nothing
  gemm.Apply(&one, 1, 1, y.data(), out);
  EXPECT_EQ(y, want);

  PackedGemm too_large = PackConv1d({{65520.0f}}, {{0.0f}}, 1, 1);
  EXPECT_THROW(too_large.RoundToHalf(), std::invalid_argument);
}

TEST(PackedGemmTest, HalfWeightsGiveTheBitsOfTheRoundedWeightsInFloat) {
  // Rounding after packing and computing on halves gives, to the bit, what packing
  // the rounded weights as floats gives (the same kernel order on either storage),
  // for windows, strides, partial tiles, batches that reach 6-row tiles and
  // accumulation; and it is not what the unrounded weights give.
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  const int in = 5, out = 21;
  bool differs_from_float = false;
  for (int length : {1, 4, 7})
    for (int k : {1, 5})
      for (int stride : {1, 2})
        for (int samples : {1, 5}) {
          const int pad = k / 2, rows = (length + stride - 1) / stride;
          std::vector<float> w(size_t(out) * in * k), b(out), x(size_t(samples) * length * in);
          for (std::vector<float>* v : {&w, &b, &x})
            for (float& e : *v) e = u(rng);
          std::vector<float> rounded = w;
          for (float& e : rounded) e = static_cast<float>(static_cast<_Float16>(e));
          PackedGemm half = PackConv1d(w, b, in, k);
          half.RoundToHalf();
          const PackedGemm as_float = PackConv1d(rounded, b, in, k), exact = PackConv1d(w, b, in, k);
          const PackedGemm::Window window{in, stride, pad, length};
          const PackedGemm::Batch batch{samples, std::ptrdiff_t(length) * in,
                                        std::ptrdiff_t(rows) * out};
          for (bool accumulate : {false, true}) {
            std::vector<float> y_half(size_t(samples) * rows * out, 0.5f), y_float(y_half),
                y_exact(y_half);
            half.ApplyWindow(x.data(), window, rows, y_half.data(), out, accumulate, batch);
            as_float.ApplyWindow(x.data(), window, rows, y_float.data(), out, accumulate,
                                 batch);
            exact.ApplyWindow(x.data(), window, rows, y_exact.data(), out, accumulate, batch);
            EXPECT_EQ(y_half, y_float) << "length " << length << " k " << k << " stride "
                                       << stride << " samples " << samples;
            differs_from_float |= y_half != y_exact;
          }
        }
  EXPECT_TRUE(differs_from_float);
}

}  // namespace
}  // namespace glimpse::internal
