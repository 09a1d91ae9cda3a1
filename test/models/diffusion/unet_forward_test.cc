// Tests for models/diffusion/unet_forward.h and unet_layers.h: the layers against
// hand-computed values, and the whole network against a slow reference written from
// the layer definitions (plain loops, double precision) on random weights.
#include "models/diffusion/unet_forward.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "models/diffusion/unet_layers.h"
#include "test/models/diffusion/unet_test_weights.h"

namespace glimpse {
namespace {

using ::testing::HasSubstr;

// Float round-off of the layers against their double definitions.
constexpr double kLayerTolerance = 1e-5;
// The float network against the double reference, relative to max(1, max |eps|): a
// few thousand float products per output, through a dozen GroupNorms.
constexpr double kForwardTolerance = 1e-4;

using Signal = std::vector<std::vector<double>>;  // [channel][position]

// What the residual blocks see: c = [s(t), obs] for FiLM, the memory tokens m_j for
// cross-attention.
struct Cond {
  std::vector<double> c;
  std::vector<std::vector<double>> memory;
};

double MishOf(double x) { return x > 20.0 ? x : x * std::tanh(std::log1p(std::exp(x))); }

// The network of unet_config.h, written for reading rather than speed.
class ReferenceUnet {
 public:
  ReferenceUnet(const UnetConfig& config, const TensorMap& weights)
      : c_(config), w_(weights) {}

  // x and the result: horizon x action_dim, row-major.
  std::vector<double> Forward(int t, const std::vector<float>& x,
                              const std::vector<float>& obs) const {
    const int e = c_.step_embed_dim, half = e / 2;
    std::vector<double> emb(e);
    for (int k = 0; k < half; ++k) {
      const double f = std::exp(-k * std::log(10000.0) / (half - 1));
      emb[k] = std::sin(t * f);
      emb[half + k] = std::cos(t * f);
    }
    std::vector<double> hidden = Linear("step_encoder.linear1", emb);
    for (double& v : hidden) v = MishOf(v);
    Cond cond;
    cond.c = Linear("step_encoder.linear2", hidden);
    if (c_.conditioning == UnetConditioning::kCrossAttention) {
      cond.memory.push_back(Linear("tokens.step", cond.c));
      for (int k = 0; k < c_.cond_tokens; ++k) {
        const int chunk = c_.cond_dim / c_.cond_tokens;
        const std::vector<double> o(obs.begin() + k * chunk, obs.begin() + (k + 1) * chunk);
        std::vector<double> token = Linear("tokens.obs", o);
        for (int i = 0; i < c_.token_dim; ++i)
          token[i] += P("tokens.position").values[k * c_.token_dim + i];
        cond.memory.push_back(token);
      }
    }
    cond.c.insert(cond.c.end(), obs.begin(), obs.end());

    Signal s(c_.action_dim, std::vector<double>(c_.horizon));
    for (int l = 0; l < c_.horizon; ++l)
      for (int a = 0; a < c_.action_dim; ++a) s[a][l] = x[l * c_.action_dim + a];
    const int levels = static_cast<int>(c_.down_dims.size());
    std::vector<Signal> skips;
    for (int i = 0; i < levels; ++i) {
      const std::string p = "down." + std::to_string(i);
      s = Res(p + ".res.0", s, cond);
      s = Res(p + ".res.1", s, cond);
      skips.push_back(s);
      if (i < levels - 1) s = Conv(p + ".downsample", s, 2);
    }
    s = Res("mid.1", Res("mid.0", s, cond), cond);
    for (int ind = 0; ind < levels - 1; ++ind) {
      const std::string p = "up." + std::to_string(ind);
      const Signal skip = skips.back();
      skips.pop_back();
      s.insert(s.end(), skip.begin(), skip.end());
      s = Res(p + ".res.1", Res(p + ".res.0", s, cond), cond);
      s = ConvTranspose(p + ".upsample", s);
    }
    s = Conv("final.conv0", s, 1);
    Norm("final.norm0", s);
    for (auto& row : s)
      for (double& v : row) v = MishOf(v);
    s = Conv("final.out", s, 1);
    std::vector<double> eps(c_.horizon * c_.action_dim);
    for (int l = 0; l < c_.horizon; ++l)
      for (int a = 0; a < c_.action_dim; ++a) eps[l * c_.action_dim + a] = s[a][l];
    return eps;
  }

 private:
  const FloatTensor& P(const std::string& name) const { return w_.at(name); }

  std::vector<double> Linear(const std::string& p, const std::vector<double>& x) const {
    const FloatTensor& w = P(p + ".weight");
    const int out = w.shape[0], in = w.shape[1];
    std::vector<double> y(out);
    for (int o = 0; o < out; ++o) {
      y[o] = P(p + ".bias").values[o];
      for (int i = 0; i < in; ++i) y[o] += w.values[o * in + i] * x[i];
    }
    return y;
  }

  // Zero padding k / 2.
  Signal Conv(const std::string& p, const Signal& x, int stride) const {
    const FloatTensor& w = P(p + ".weight");
    const int out = w.shape[0], in = w.shape[1], k = w.shape[2];
    const int length = x[0].size(), out_length = (length - 1) / stride + 1;
    Signal y(out, std::vector<double>(out_length));
    for (int o = 0; o < out; ++o)
      for (int l = 0; l < out_length; ++l) {
        double sum = P(p + ".bias").values[o];
        for (int i = 0; i < in; ++i)
          for (int j = 0; j < k; ++j) {
            const int s = stride * l + j - k / 2;
            if (s >= 0 && s < length) sum += w.values[(o * in + i) * k + j] * x[i][s];
          }
        y[o][l] = sum;
      }
    return y;
  }

  Signal ConvTranspose(const std::string& p, const Signal& x) const {
    const FloatTensor& w = P(p + ".weight");
    const int in = w.shape[0], out = w.shape[1], length = x[0].size();
    Signal y(out, std::vector<double>(2 * length));
    for (int o = 0; o < out; ++o)
      for (int m = 0; m < 2 * length; ++m) y[o][m] = P(p + ".bias").values[o];
    for (int i = 0; i < in; ++i)
      for (int o = 0; o < out; ++o)
        for (int l = 0; l < length; ++l)
          for (int j = 0; j < 4; ++j) {
            const int m = 2 * l + j - 1;
            if (m >= 0 && m < 2 * length)
              y[o][m] += w.values[(i * out + o) * 4 + j] * x[i][l];
          }
    return y;
  }

  void Norm(const std::string& p, Signal& x) const {
    const int channels = x.size(), length = x[0].size(), per = channels / c_.groups;
    for (int g = 0; g < c_.groups; ++g) {
      double mean = 0, var = 0;
      for (int c = g * per; c < (g + 1) * per; ++c)
        for (double v : x[c]) mean += v;
      mean /= per * length;
      for (int c = g * per; c < (g + 1) * per; ++c)
        for (double v : x[c]) var += (v - mean) * (v - mean);
      var /= per * length;
      for (int c = g * per; c < (g + 1) * per; ++c)
        for (double& v : x[c])
          v = (v - mean) / std::sqrt(var + 1e-5) * P(p + ".weight").values[c] +
              P(p + ".bias").values[c];
    }
  }

  // h + Attention(h, memory), per position, as unet_config.h writes it.
  void Attend(const std::string& p, const std::vector<std::vector<double>>& memory,
              Signal& h) const {
    const int b = h.size(), length = h[0].size(), heads = c_.attention_heads;
    const int dh = b / heads;
    std::vector<std::vector<double>> k, v;
    for (const auto& m : memory) {
      k.push_back(Linear(p + ".key", m));
      v.push_back(Linear(p + ".value", m));
    }
    for (int l = 0; l < length; ++l) {
      std::vector<double> row(b);
      for (int c = 0; c < b; ++c) row[c] = h[c][l];
      const std::vector<double> q = Linear(p + ".query", row);
      std::vector<double> o(b, 0.0);
      for (int head = 0; head < heads; ++head) {
        std::vector<double> score(memory.size());
        double total = 0;
        for (size_t j = 0; j < memory.size(); ++j) {
          for (int d = head * dh; d < (head + 1) * dh; ++d) score[j] += q[d] * k[j][d];
          score[j] = std::exp(score[j] / std::sqrt(dh));
          total += score[j];
        }
        for (size_t j = 0; j < memory.size(); ++j)
          for (int d = head * dh; d < (head + 1) * dh; ++d)
            o[d] += score[j] / total * v[j][d];
      }
      const std::vector<double> out = Linear(p + ".out", o);
      for (int c = 0; c < b; ++c) h[c][l] += out[c];
    }
  }

  Signal Res(const std::string& p, const Signal& x, const Cond& cond) const {
    Signal h = Conv(p + ".conv0", x, 1);
    Norm(p + ".norm0", h);
    for (auto& row : h)
      for (double& v : row) v = MishOf(v);
    const int b = h.size();
    if (c_.conditioning == UnetConditioning::kCrossAttention) {
      Attend(p + ".attention", cond.memory, h);
    } else {
      std::vector<double> mish_cond(cond.c);
      for (double& v : mish_cond) v = MishOf(v);
      const std::vector<double> film = Linear(p + ".film", mish_cond);
      for (int c = 0; c < b; ++c)
        for (double& v : h[c]) v = film[c] * v + film[b + c];
    }
    h = Conv(p + ".conv1", h, 1);
    Norm(p + ".norm1", h);
    for (auto& row : h)
      for (double& v : row) v = MishOf(v);
    const Signal r = static_cast<int>(x.size()) != b ? Conv(p + ".residual", x, 1) : x;
    for (int c = 0; c < b; ++c)
      for (size_t l = 0; l < h[c].size(); ++l) h[c][l] += r[c][l];
    return h;
  }

  UnetConfig c_;
  const TensorMap& w_;
};

std::vector<float> RandomVector(int n, std::mt19937& rng, float scale) {
  std::normal_distribution<float> normal(0.0f, scale);
  std::vector<float> v(n);
  for (float& x : v) x = normal(rng);
  return v;
}

// Max |eps - reference| / max(1, max |reference|) over a few steps and inputs.
double ForwardError(const UnetConfig& config, uint32_t seed) {
  const TensorMap weights = RandomUnetWeights(config, seed, 1.0f);
  UnetForward net(config, weights);
  const ReferenceUnet reference(config, weights);
  std::mt19937 rng(seed + 1);
  const std::vector<float> obs = RandomVector(config.cond_dim, rng, 1.0f);
  net.SetCondition(obs);
  double worst = 0;
  for (int t : {0, 1, 42, UnetForward::kNumTrainSteps - 1}) {
    const std::vector<float> x =
        RandomVector(config.horizon * config.action_dim, rng, 1.0f);
    std::vector<float> eps(x.size());
    net.PredictNoise(t, x, eps);
    const std::vector<double> want = reference.Forward(t, x, obs);
    double scale = 1, error = 0;
    for (size_t i = 0; i < want.size(); ++i) {
      scale = std::max(scale, std::abs(want[i]));
      error = std::max(error, std::abs(eps[i] - want[i]));
    }
    worst = std::max(worst, error / scale);
  }
  return worst;
}

TEST(UnetForwardTest, MishKnownValues) {
  std::vector<float> x = {0.0f, 1.0f, -1.0f, 25.0f};
  internal::Mish(x);
  EXPECT_EQ(x[0], 0.0f);
  EXPECT_NEAR(x[1], 0.8650983882673103, kLayerTolerance);
  EXPECT_NEAR(x[2], -0.30340146137410895, kLayerTolerance);
  EXPECT_EQ(x[3], 25.0f);
  // Longer than one internal chunk, across the whole range.
  std::vector<float> y(1000);
  for (size_t i = 0; i < y.size(); ++i) y[i] = -40.0f + 0.08f * i;
  std::vector<float> mish = y;
  internal::Mish(mish);
  for (size_t i = 0; i < y.size(); ++i)
    EXPECT_NEAR(mish[i], MishOf(y[i]), kLayerTolerance * std::max(1.0f, std::abs(y[i])))
        << "x = " << y[i];
}

TEST(UnetForwardTest, SinusoidalEmbedding) {
  std::vector<float> emb(8);
  internal::SinusoidalEmbedding(0, emb);
  EXPECT_THAT(emb, ::testing::ElementsAre(0, 0, 0, 0, 1, 1, 1, 1));
  // half = 4: f_k = 10000^(-k / 3) = 1, 0.0464159, 0.00215443, 0.0001.
  internal::SinusoidalEmbedding(3, emb);
  const double f[] = {1.0, 0.046415888336127795, 0.0021544346900318843, 1e-4};
  for (int k = 0; k < 4; ++k) {
    EXPECT_NEAR(emb[k], std::sin(3 * f[k]), kLayerTolerance);
    EXPECT_NEAR(emb[4 + k], std::cos(3 * f[k]), kLayerTolerance);
  }
}

TEST(UnetForwardTest, GroupNormOfKnownVector) {
  // x [length 2, channels 4], two groups of two channels: group 0 (channels 0, 1) =
  // {1, 2, 3, 4}, mean 2.5, variance 1.25; group 1 = {10, 10, 10, 14}, mean 11, var 3.
  std::vector<float> x = {1, 2, 10, 10, 3, 4, 10, 14};
  const std::vector<float> gamma = {1, 2, 1, 1}, beta = {0, 0, 1, -1};
  internal::GroupNorm(2, 2, gamma, beta, x);
  const double s0 = 1 / std::sqrt(1.25 + 1e-5), s1 = 1 / std::sqrt(3 + 1e-5);
  const double want[] = {-1.5 * s0, 2 * -0.5 * s0, 1 - 1 * s1, -1 - 1 * s1,
                         0.5 * s0,  2 * 1.5 * s0,  1 - 1 * s1, -1 + 3 * s1};
  for (int i = 0; i < 8; ++i) EXPECT_NEAR(x[i], want[i], kLayerTolerance) << i;
}

TEST(UnetForwardTest, MatchesReferenceOnSmallConfig) {
  EXPECT_LT(ForwardError(SmallUnetConfig(), 11), kForwardTolerance);
}

TEST(UnetForwardTest, MatchesReferenceOnOtherShapes) {
  UnetConfig one_level = SmallUnetConfig();  // no downsample, no up path
  one_level.down_dims = {8};
  EXPECT_LT(ForwardError(one_level, 12), kForwardTolerance);
  UnetConfig three_levels = SmallUnetConfig();  // kernel 5 on length 2, no observation
  three_levels.down_dims = {8, 12, 16};
  three_levels.kernel_size = 5;
  three_levels.cond_dim = 0;
  three_levels.action_dim = 2;
  EXPECT_LT(ForwardError(three_levels, 13), kForwardTolerance);
}

TEST(UnetForwardTest, MatchesReferenceOnDefaultConfig) {
  UnetConfig config;
  config.cond_dim = 48;
  EXPECT_LT(ForwardError(config, 14), kForwardTolerance);
}

TEST(UnetForwardTest, CrossAttentionMatchesReferenceOnSmallConfig) {
  EXPECT_LT(ForwardError(SmallCrossAttentionConfig(), 21), kForwardTolerance);
}

TEST(UnetForwardTest, CrossAttentionMatchesReferenceOnOtherShapes) {
  UnetConfig one_head = SmallCrossAttentionConfig();  // tokens as wide as level 0
  one_head.attention_heads = 1;
  one_head.token_dim = 8;
  one_head.cond_tokens = 3;
  EXPECT_LT(ForwardError(one_head, 22), kForwardTolerance);
  UnetConfig step_only = SmallCrossAttentionConfig();  // memory = the step token alone
  step_only.cond_dim = 0;
  step_only.cond_tokens = 0;
  step_only.down_dims = {8, 12, 16};
  step_only.attention_heads = 4;
  EXPECT_LT(ForwardError(step_only, 23), kForwardTolerance);
  UnetConfig many_tokens = SmallCrossAttentionConfig();  // 13 columns: two panels
  many_tokens.cond_dim = 12;
  many_tokens.cond_tokens = 12;
  EXPECT_LT(ForwardError(many_tokens, 24), kForwardTolerance);
}

TEST(UnetForwardTest, CrossAttentionMatchesReferenceOnDefaultConfig) {
  UnetConfig config;
  config.conditioning = UnetConditioning::kCrossAttention;
  config.cond_dim = 56;  // 2 frames of 5 obstacles
  config.cond_tokens = 2;
  EXPECT_LT(ForwardError(config, 25), kForwardTolerance);
}

// The output depends on the condition and the step, is the same again for the same
// ones (a call at another step in between rewrites any per-step state), and a copy
// made after SetCondition computes the same.
void ExpectDeterministicAcrossConditionsAndCopies(const UnetConfig& config,
                                                  uint32_t seed) {
  UnetForward net(config, RandomUnetWeights(config, seed, 1.0f));
  std::mt19937 rng(seed + 1);
  const std::vector<float> obs1 = RandomVector(config.cond_dim, rng, 1.0f),
                           obs2 = RandomVector(config.cond_dim, rng, 1.0f);
  const size_t n = size_t(config.horizon) * config.action_dim;
  const std::vector<float> x = RandomVector(static_cast<int>(n), rng, 1.0f);
  std::vector<float> first(n), again(n), other(n), copied(n), other_step(n);
  net.SetCondition(obs1);
  net.PredictNoise(17, x, first);
  UnetForward copy = net;
  net.PredictNoise(60, x, other_step);
  net.SetCondition(obs2);
  net.PredictNoise(17, x, other);
  EXPECT_NE(first, other);
  EXPECT_NE(first, other_step);
  net.SetCondition(obs1);
  net.PredictNoise(17, x, again);
  copy.PredictNoise(17, x, copied);
  EXPECT_EQ(first, again);
  EXPECT_EQ(first, copied);
}

// A batch of samples with their own conditions gives each sample the bits it gets
// alone, at every step, also after a larger batch grew the buffers and a smaller one
// follows.
void ExpectBatchMatchesSamplesAlone(const UnetConfig& config, uint32_t seed,
                                    WeightPrecision precision = WeightPrecision::kFloat) {
  UnetForward batched(config, RandomUnetWeights(config, seed, 1.0f), precision),
      alone = batched;
  std::mt19937 rng(seed + 2);
  const size_t n = size_t(config.horizon) * config.action_dim, dim = config.cond_dim;
  for (int samples : {3, 5, 2}) {
    const std::vector<float> obs = RandomVector(int(samples * dim), rng, 1.0f),
                             x = RandomVector(int(samples * n), rng, 1.0f);
    batched.SetConditions(obs, samples);
    EXPECT_EQ(batched.samples(), samples);
    for (int t : {0, 17, 99}) {
      std::vector<float> eps(samples * n), one(n);
      batched.PredictNoise(t, x, eps);
      for (int s = 0; s < samples; ++s) {
        alone.SetCondition(std::span(obs).subspan(s * dim, dim));
        alone.PredictNoise(t, std::span(x).subspan(s * n, n), one);
        EXPECT_TRUE(std::equal(one.begin(), one.end(), eps.begin() + s * n))
            << "samples " << samples << " sample " << s << " t " << t;
      }
    }
  }
}

TEST(UnetForwardTest, BatchMatchesSamplesAlone) {
  ExpectBatchMatchesSamplesAlone(SmallUnetConfig(), 11);
}

TEST(UnetForwardTest, CrossAttentionBatchMatchesSamplesAlone) {
  ExpectBatchMatchesSamplesAlone(SmallCrossAttentionConfig(), 12);
}

TEST(UnetForwardTest, HalfWeightsBatchMatchesSamplesAlone) {
  ExpectBatchMatchesSamplesAlone(SmallUnetConfig(), 13, WeightPrecision::kHalf);
  ExpectBatchMatchesSamplesAlone(SmallCrossAttentionConfig(), 14, WeightPrecision::kHalf);
}

// Half-precision weights compute exactly what float weights rounded to half compute
// (every convolution's weights, nothing else: a norm or FiLM weight rounded too, or a
// convolution left out, would change bits), and differ from the unrounded network by
// rounding-sized amounts only.
TEST(UnetForwardTest, HalfWeightsAreTheConvolutionWeightsRounded) {
  UnetConfig default_film;
  default_film.cond_dim = 48;
  for (const UnetConfig& config : {SmallUnetConfig(), SmallCrossAttentionConfig(), default_film}) {
    const TensorMap weights = RandomUnetWeights(config, 21, 1.0f);
    UnetForward half(config, weights, WeightPrecision::kHalf),
        rounded(config, RoundConvolutionWeightsToHalf(weights)), exact(config, weights);
    EXPECT_EQ(half.precision(), WeightPrecision::kHalf);
    EXPECT_EQ(exact.precision(), WeightPrecision::kFloat);
    std::mt19937 rng(22);
    const std::vector<float> obs = RandomVector(config.cond_dim, rng, 1.0f);
    const size_t n = size_t(config.horizon) * config.action_dim;
    for (UnetForward* net : {&half, &rounded, &exact}) net->SetCondition(obs);
    for (int t : {0, 50, 99}) {
      const std::vector<float> x = RandomVector(static_cast<int>(n), rng, 1.0f);
      std::vector<float> eps_half(n), eps_rounded(n), eps_exact(n);
      half.PredictNoise(t, x, eps_half);
      rounded.PredictNoise(t, x, eps_rounded);
      exact.PredictNoise(t, x, eps_exact);
      EXPECT_EQ(eps_half, eps_rounded) << "t " << t;
      EXPECT_NE(eps_half, eps_exact) << "t " << t;
      double scale = 1, error = 0;
      for (size_t i = 0; i < n; ++i) {
        scale = std::max(scale, double(std::abs(eps_exact[i])));
        error = std::max(error, double(std::abs(eps_half[i] - eps_exact[i])));
      }
      // Weights off by at most 2^-11 relative: the outputs by about that, not more.
      EXPECT_LT(error / scale, 1e-2) << "t " << t;
    }
  }
}

TEST(UnetForwardTest, WeightPrecisionNames) {
  EXPECT_EQ(WeightPrecisionFromName("float"), WeightPrecision::kFloat);
  EXPECT_EQ(WeightPrecisionFromName("half"), WeightPrecision::kHalf);
  EXPECT_STREQ(WeightPrecisionName(WeightPrecision::kHalf), "half");
  EXPECT_STREQ(WeightPrecisionName(WeightPrecision::kFloat), "float");
  try {
    WeightPrecisionFromName("double");
    FAIL() << "expected a throw";
  } catch (const std::invalid_argument& e) {
    EXPECT_THAT(e.what(), ::testing::HasSubstr("'double'; expected float or half"));
  }
}

TEST(UnetForwardTest, CrossAttentionDeterministicAcrossConditionsAndCopies) {
  ExpectDeterministicAcrossConditionsAndCopies(SmallCrossAttentionConfig(), 8);
}

// Each parameter of the config's contract, removed in turn, is named as missing.
void ExpectEveryMissingParameterNamed(const UnetConfig& config, uint32_t seed) {
  const TensorMap weights = RandomUnetWeights(config, seed, 1.0f);
  for (const UnetParameter& p : UnetParameters(config)) {
    TensorMap missing = weights;
    missing.erase(p.name);
    try {
      UnetForward net(config, missing);
      ADD_FAILURE() << "no error without " << p.name;
    } catch (const std::invalid_argument& e) {
      EXPECT_THAT(e.what(), HasSubstr("'" + p.name + "' is missing")) << e.what();
    }
  }
}

TEST(UnetForwardTest, CrossAttentionMissingParameterIsNamed) {
  const UnetConfig config = SmallCrossAttentionConfig();
  ExpectEveryMissingParameterNamed(config, 10);
  // A FiLM model's weights are not a cross-attention network's.
  EXPECT_THAT([&] { UnetForward n(config, RandomUnetWeights(SmallUnetConfig(), 1, 1.0f)); },
              ::testing::ThrowsMessage<std::invalid_argument>(
                  HasSubstr("'tokens.step.weight' is missing")));
}

TEST(UnetForwardTest, DeterministicAcrossCallsConditionsAndCopies) {
  ExpectDeterministicAcrossConditionsAndCopies(SmallUnetConfig(), 3);
}

TEST(UnetForwardTest, EveryMissingParameterIsNamed) {
  ExpectEveryMissingParameterNamed(SmallUnetConfig(), 5);
}

TEST(UnetForwardTest, WrongShapeIsNamedWithBothShapes) {
  const UnetConfig config = SmallUnetConfig();
  TensorMap weights = RandomUnetWeights(config, 6, 1.0f);
  weights["up.0.res.0.conv0.weight"].shape = {8, 32, 1};  // same count, wrong layout
  try {
    UnetForward net(config, weights);
    ADD_FAILURE() << "no error";
  } catch (const std::invalid_argument& e) {
    EXPECT_THAT(e.what(), HasSubstr("'up.0.res.0.conv0.weight' has shape [8, 32, 1]; "
                                    "expected [8, 32, 3]"));
  }
}

TEST(UnetForwardTest, MisuseThrows) {
  const UnetConfig config = SmallUnetConfig();
  const TensorMap weights = RandomUnetWeights(config, 7, 1.0f);
  UnetForward net(config, weights);
  std::vector<float> x(24), eps(24);
  EXPECT_THROW(net.PredictNoise(0, x, eps), std::logic_error);  // no condition yet
  const std::vector<float> too_short(4);
  try {
    net.SetCondition(too_short);
    ADD_FAILURE() << "no error";
  } catch (const std::invalid_argument& e) {
    EXPECT_THAT(e.what(), HasSubstr("observation has 4 entries; cond_dim = 5"));
  }
  EXPECT_THROW(net.SetConditions(std::vector<float>(5), 0), std::invalid_argument);
  EXPECT_THROW(net.SetConditions(std::vector<float>(5), 2), std::invalid_argument);
  net.SetConditions(std::vector<float>(10), 2);
  EXPECT_THROW(net.PredictNoise(0, x, eps), std::invalid_argument);  // a batch of 2
  net.SetCondition(std::vector<float>(5));
  EXPECT_THROW(net.PredictNoise(UnetForward::kNumTrainSteps, x, eps),
               std::invalid_argument);
  EXPECT_THROW(net.PredictNoise(0, std::vector<float>(23), eps), std::invalid_argument);
  UnetConfig bad = config;
  bad.kernel_size = 4;
  EXPECT_THAT(
      [&] { UnetForward n(bad, weights); },
      ::testing::ThrowsMessage<std::invalid_argument>(HasSubstr("kernel_size = 4")));
}

}  // namespace
}  // namespace glimpse
