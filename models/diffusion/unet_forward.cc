#include "models/diffusion/unet_forward.h"

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <sstream>
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>

#include "models/diffusion/unet_layers.h"

namespace glimpse {
namespace internal {
namespace {

using RowMatrixXf = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
using ConstMatMap = Eigen::Map<const RowMatrixXf>;

struct Norm {
  std::vector<float> gamma, beta;
};
// Cross-attention of a block of width b, in the folded form that PredictNoise runs.
// Head h's score of memory token j at position l is h_l . u_hj + c_hj, with
// u_hj = W_q^h^T k_j^h / sqrt(d_h) and c_hj = b_q^h . k_j^h / sqrt(d_h); its output is
// b_out + sum_hj w_hjl vw_hj with vw_hj = W_out[:, head h] v_j^h. With few tokens (3
// by default) both are rank-(heads x tokens) products, about 12 b multiply-adds a
// position where the unfolded query and output projections would take 2 b^2.
struct Attention {
  int heads = 0, head_dim = 0;
  RowMatrixXf query_w, key_w, value_w, out_w;  // [b, b], [b, T], [b, T], [b, b]
  Eigen::RowVectorXf query_b, key_b, value_b, out_b;
  // Of the step token m_0 for every t, row t: u and vw [kNumTrainSteps, heads b] with
  // head h at columns [h b, (h + 1) b), c [kNumTrainSteps, heads].
  RowMatrixXf step_u, step_c, step_vw;
};
struct Block {
  int in = 0, out = 0;
  PackedGemm conv0, conv1, residual;  // residual only when in != out
  Norm norm0, norm1;
  RowMatrixXf film_obs_w;  // [2 out, cond_dim]: the film.weight columns on Mish(obs)
  RowMatrixXf film_step;   // [kNumTrainSteps, 2 out]: row t = W_s Mish(s(t)) + film.bias
  Attention attention;     // cross-attention only, in place of the two above
};
struct Network {
  UnetConfig config;
  // Cross-attention: the observation tokens' Linear and position embedding.
  RowMatrixXf token_obs_w, token_position;  // [T, cond_dim / n], [n, T]
  Eigen::RowVectorXf token_obs_b;
  std::vector<Block> blocks;  // down (2 a level), mid (2), up (2 a level): call order
  std::vector<PackedGemm> downsample, upsample;  // upsample: phases 0 and 1 a level
  PackedGemm final_conv, final_out;
  Norm final_norm;
  WeightPrecision precision = WeightPrecision::kFloat;
};

template <typename... T>
std::invalid_argument Error(const T&... parts) {
  std::ostringstream message;
  (message << ... << parts);
  return std::invalid_argument(message.str());
}

std::string ShapeString(const std::vector<int64_t>& shape) {
  std::string s = "[";
  for (size_t i = 0; i < shape.size(); ++i)
    s += (i ? ", " : "") + std::to_string(shape[i]);
  return s + "]";
}

const std::vector<float>& Get(const TensorMap& weights, const std::string& name,
                              const std::vector<int64_t>& shape) {
  const auto it = weights.find(name);
  const std::string what = "UnetForward: parameter '" + name + "' ";
  if (it == weights.end())
    throw Error(what, "is missing; expected shape ", ShapeString(shape));
  const FloatTensor& t = it->second;
  if (t.shape != shape)
    throw Error(what, "has shape ", ShapeString(t.shape), "; expected ",
                ShapeString(shape));
  if (static_cast<int64_t>(t.values.size()) != t.numel())
    throw Error(what, "holds ", t.values.size(), " values for shape ",
                ShapeString(shape));
  return t.values;
}

PackedGemm GetConv(const TensorMap& w, const std::string& p, int in, int out, int k) {
  return PackConv1d(Get(w, p + ".weight", {out, in, k}), Get(w, p + ".bias", {out}), in,
                    k);
}

Norm GetNorm(const TensorMap& w, const std::string& p, int channels) {
  return {Get(w, p + ".weight", {channels}), Get(w, p + ".bias", {channels})};
}

RowMatrixXf GetMatrix(const TensorMap& w, const std::string& name, int rows, int cols) {
  return ConstMatMap(Get(w, name, {rows, cols}).data(), rows, cols);
}

Eigen::RowVectorXf GetVector(const TensorMap& w, const std::string& name, int size) {
  return Eigen::Map<const Eigen::RowVectorXf>(Get(w, name, {size}).data(), size);
}

// linear(x) for the rows of x, Linear weight [out, in].
RowMatrixXf Linear(const TensorMap& w, const std::string& p, const RowMatrixXf& x,
                   int out) {
  const int in = static_cast<int>(x.cols());
  RowMatrixXf y =
      x * ConstMatMap(Get(w, p + ".weight", {out, in}).data(), out, in).transpose();
  y.rowwise() +=
      Eigen::Map<const Eigen::RowVectorXf>(Get(w, p + ".bias", {out}).data(), out);
  return y;
}

// Mish(linear(x)) for the rows of x, Linear weight [out, in].
RowMatrixXf MishLinear(const TensorMap& w, const std::string& p, const RowMatrixXf& x,
                       int out) {
  RowMatrixXf y = Linear(w, p, x, out);
  Mish({y.data(), size_t(y.size())});
  return y;
}

// The folded terms (struct Attention) of memory tokens m [r, T], row i of each output
// for token i: u, vw [r, heads b], c [r, heads]. A token at a time: matrix-vector
// products, where Eigen's matrix product would first repack the weights for only 2
// observation tokens (SetCondition 290 -> 206 us at the default size). About 2 b^2
// multiply-adds a token: the price, once a decision, of the cheap forward passes.
void AttentionTerms(const Attention& a, const RowMatrixXf& m, RowMatrixXf& u,
                    RowMatrixXf& c, RowMatrixXf& vw) {
  const int b = static_cast<int>(a.out_w.rows()), dh = a.head_dim;
  const float scale = 1.0f / std::sqrt(static_cast<float>(dh));
  u.resize(m.rows(), a.heads * b);
  c.resize(m.rows(), a.heads);
  vw.resize(m.rows(), a.heads * b);
  Eigen::RowVectorXf k(b), v(b);
  for (Eigen::Index i = 0; i < m.rows(); ++i) {
    k.noalias() = m.row(i) * a.key_w.transpose();
    k += a.key_b;
    v.noalias() = m.row(i) * a.value_w.transpose();
    v += a.value_b;
    for (int h = 0; h < a.heads; ++h) {
      const auto kh = k.segment(h * dh, dh);
      u.row(i).segment(h * b, b).noalias() = scale * kh * a.query_w.middleRows(h * dh, dh);
      c(i, h) = scale * kh.dot(a.query_b.segment(h * dh, dh));
      vw.row(i).segment(h * b, b).noalias() =
          v.segment(h * dh, dh) * a.out_w.middleCols(h * dh, dh).transpose();
    }
  }
}

// step_tokens: [kNumTrainSteps, token_dim], row t = m_0(t).
Attention GetAttention(const TensorMap& w, const UnetConfig& config, const std::string& p,
                       int b, const RowMatrixXf& step_tokens) {
  const int td = config.token_dim;
  Attention a;
  a.heads = config.attention_heads;
  a.head_dim = b / a.heads;
  a.query_w = GetMatrix(w, p + ".query.weight", b, b);
  a.query_b = GetVector(w, p + ".query.bias", b);
  a.key_w = GetMatrix(w, p + ".key.weight", b, td);
  a.key_b = GetVector(w, p + ".key.bias", b);
  a.value_w = GetMatrix(w, p + ".value.weight", b, td);
  a.value_b = GetVector(w, p + ".value.bias", b);
  a.out_w = GetMatrix(w, p + ".out.weight", b, b);
  a.out_b = GetVector(w, p + ".out.bias", b);
  AttentionTerms(a, step_tokens, a.step_u, a.step_c, a.step_vw);
  return a;
}

// mish_step: [kNumTrainSteps, step_embed_dim], row t = Mish(s(t)); step_tokens: m_0(t)
// (cross-attention only).
Block GetBlock(const TensorMap& w, const UnetConfig& config, const std::string& p, int in,
               int out, const RowMatrixXf& mish_step, const RowMatrixXf& step_tokens) {
  const int e = config.step_embed_dim, k = config.kernel_size;
  Block block;
  block.in = in;
  block.out = out;
  block.conv0 = GetConv(w, p + ".conv0", in, out, k);
  block.norm0 = GetNorm(w, p + ".norm0", out);
  block.conv1 = GetConv(w, p + ".conv1", out, out, k);
  block.norm1 = GetNorm(w, p + ".norm1", out);
  if (in != out) block.residual = GetConv(w, p + ".residual", in, out, 1);
  if (config.conditioning == UnetConditioning::kCrossAttention) {
    block.attention = GetAttention(w, config, p + ".attention", out, step_tokens);
    return block;
  }
  const ConstMatMap film(
      Get(w, p + ".film.weight", {2 * out, e + config.cond_dim}).data(), 2 * out,
      e + config.cond_dim);
  block.film_obs_w = film.rightCols(config.cond_dim);
  block.film_step = mish_step * film.leftCols(e).transpose();
  block.film_step.rowwise() += Eigen::Map<const Eigen::RowVectorXf>(
      Get(w, p + ".film.bias", {2 * out}).data(), 2 * out);
  return block;
}

}  // namespace
}  // namespace internal

struct UnetForward::Impl {
  std::shared_ptr<const internal::Network> net;
  int samples = 1;  // the batch of the last SetConditions
  // Per sample and block (index sample * blocks + block): W_o Mish(obs), [2 out].
  std::vector<Eigen::VectorXf> film_obs;
  // Cross-attention, per sample and block: the folded attention (internal::Attention)
  // as two packed GEMMs over the heads x (1 + cond_tokens) memory columns, column
  // h (n + 1) + j for head h, token j. scores: [columns, b], the weights u_hj and biases
  // c_hj; mix: [b, columns], the vw_hj and b_out. Token 0's entries are written for t
  // by each RunBlock, the others by SetConditions.
  std::vector<internal::PackedGemm> scores, mix;
  bool condition_set = false;
  // Signals [length, channels] of sample b start margin + b stride floats into their
  // buffer: a window's start pointer (x - pad channels) stays inside the buffer, and
  // the gap of `margin` floats between samples is never read (padding is skipped).
  size_t margin = 0, stride = 0;
  std::vector<float> a, b, h, cat, film, mish_obs;
  std::vector<float> attention;  // cross-attention: [length, columns] scores, weights
  std::vector<std::vector<float>> skips;

  float* D(std::vector<float>& v) const { return v.data() + margin; }
  internal::PackedGemm::Batch Batch() const {
    return {samples, std::ptrdiff_t(stride), std::ptrdiff_t(stride)};
  }
  size_t blocks() const { return net->blocks.size(); }

  // Buffers and per-sample terms for `count` samples (grows, never shrinks).
  void Reserve(int count) {
    const size_t size = margin + size_t(count) * stride;
    if (a.size() >= size) return;
    for (auto* v : {&a, &b, &h, &cat}) v->resize(size, 0.0f);
    for (auto& v : skips) v.resize(size, 0.0f);
    const size_t old = film_obs.empty() ? scores.size() : film_obs.size();
    for (size_t i = old; i < size_t(count) * blocks(); ++i) {
      if (!film_obs.empty()) film_obs.push_back(film_obs[i % blocks()]);
      if (!scores.empty()) {
        scores.push_back(scores[i % blocks()]);
        mix.push_back(mix[i % blocks()]);
      }
    }
  }

  // The observation tokens' entries of every block's scores and mix for one sample
  // (allocates a few small matrices: once a decision, not in PredictNoise).
  void SetMemory(int sample, std::span<const float> observation) {
    const UnetConfig& config = net->config;
    if (config.cond_dim == 0) return;
    const int n = config.cond_tokens, chunk = config.cond_dim / n;
    internal::RowMatrixXf m =
        internal::ConstMatMap(observation.data(), n, chunk) * net->token_obs_w.transpose();
    m.rowwise() += net->token_obs_b;
    m += net->token_position;
    internal::RowMatrixXf u, c, vw;
    for (size_t block = 0; block < blocks(); ++block) {
      const internal::Attention& at = net->blocks[block].attention;
      internal::AttentionTerms(at, m, u, c, vw);
      const size_t index = sample * blocks() + block;
      const int b = mix[index].out;
      for (int h = 0; h < at.heads; ++h)
        for (int j = 0; j < n; ++j) {
          const int column = h * (n + 1) + 1 + j;
          for (int kk = 0; kk < b; ++kk) scores[index].at(column, kk) = u(j, h * b + kk);
          scores[index].bias[column] = c(j, h);
          for (int o = 0; o < b; ++o) mix[index].at(o, column) = vw(j, h * b + o);
        }
    }
  }

  // hidden [length, b] += Attention(hidden, m) of block `block`, one sample, at step t.
  void Attend(int block, int sample, int t, float* hidden, int length) {
    const internal::Attention& at = net->blocks[block].attention;
    internal::PackedGemm& score = scores[sample * blocks() + block];
    internal::PackedGemm& mixer = mix[sample * blocks() + block];
    const int b = mixer.out, tokens = score.out / at.heads;
    const float* u = at.step_u.row(t).data();
    const float* vw = at.step_vw.row(t).data();
    for (int h = 0; h < at.heads; ++h) {
      const int column = h * tokens;
      for (int kk = 0; kk < b; ++kk) score.at(column, kk) = u[h * b + kk];
      score.bias[column] = at.step_c(t, h);
      for (int o = 0; o < b; ++o) mixer.at(o, column) = vw[h * b + o];
    }
    float* w = attention.data();
    score.Apply(hidden, b, length, w, score.out);
    for (int l = 0; l < length; ++l)  // softmax over each head's tokens
      for (int h = 0; h < at.heads; ++h) {
        float* row = w + l * score.out + h * tokens;
        const float top = *std::max_element(row, row + tokens);  // no overflow
        float sum = 0.0f;
        for (int j = 0; j < tokens; ++j) sum += row[j] = std::exp(row[j] - top);
        const float inverse = 1.0f / sum;
        for (int j = 0; j < tokens; ++j) row[j] *= inverse;
      }
    mixer.Apply(w, score.out, length, hidden, b, /*accumulate=*/true);
  }

  // out [length, block.out] = ResidualBlock(x [length, block.in]) for every sample;
  // uses h and film.
  void RunBlock(int index, int t, float* x, int length, float* out) {
    const internal::Block& block = net->blocks[index];
    const int in = block.in, b = block.out, pad = net->config.kernel_size / 2;
    const int groups = net->config.groups;
    const size_t n = size_t(b) * length;
    float* hidden = D(h);
    block.conv0.ApplyWindow(x, {in, 1, pad, length}, length, hidden, b, false, Batch());
    for (int sample = 0; sample < samples; ++sample) {
      float* hs = hidden + sample * stride;
      internal::GroupNorm(groups, length, block.norm0.gamma, block.norm0.beta, {hs, n});
      internal::Mish({hs, n});
      if (net->config.conditioning == UnetConditioning::kCrossAttention) {
        Attend(index, sample, t, hs, length);
        continue;
      }
      const float* step = block.film_step.row(t).data();
      const float* obs = film_obs[sample * blocks() + index].data();
      for (int c = 0; c < 2 * b; ++c) film[c] = step[c] + obs[c];
      for (int l = 0; l < length; ++l)
        for (int c = 0; c < b; ++c) hs[l * b + c] = hs[l * b + c] * film[c] + film[b + c];
    }
    block.conv1.ApplyWindow(hidden, {b, 1, pad, length}, length, out, b, false, Batch());
    for (int sample = 0; sample < samples; ++sample) {
      float* os = out + sample * stride;
      internal::GroupNorm(groups, length, block.norm1.gamma, block.norm1.beta, {os, n});
      internal::Mish({os, n});
      if (in == b) {
        const float* xs = x + sample * stride;
        for (size_t i = 0; i < n; ++i) os[i] += xs[i];
      }
    }
    if (in != b) block.residual.Apply(x, in, length, out, b, /*accumulate=*/true, Batch());
  }
};

WeightPrecision WeightPrecisionFromName(std::string_view name) {
  if (name == "float") return WeightPrecision::kFloat;
  if (name == "half") return WeightPrecision::kHalf;
  throw std::invalid_argument("unknown weight precision '" + std::string(name) +
                              "'; expected float or half");
}

const char* WeightPrecisionName(WeightPrecision precision) {
  return precision == WeightPrecision::kHalf ? "half" : "float";
}

UnetForward::UnetForward(const UnetConfig& config, const TensorMap& weights,
                         WeightPrecision precision) {
  std::string why;
  if (config.groups < 1)  // checked first: IsValid divides by groups
    throw internal::Error("UnetForward: invalid config: groups = ", config.groups,
                          "; must be >= 1");
  if (!config.IsValid(&why)) throw internal::Error("UnetForward: invalid config: ", why);
  auto net = std::make_shared<internal::Network>();
  net->config = config;
  const std::vector<int>& d = config.down_dims;
  const int levels = static_cast<int>(d.size()), e = config.step_embed_dim;

  // The step features of every t: s(t) = linear2(Mish(linear1(emb(t)))), and Mish(s(t)).
  internal::RowMatrixXf emb(kNumTrainSteps, e);
  for (int t = 0; t < kNumTrainSteps; ++t)
    internal::SinusoidalEmbedding(t, {emb.row(t).data(), size_t(e)});
  const internal::RowMatrixXf step_feature = internal::Linear(
      weights, "step_encoder.linear2",
      internal::MishLinear(weights, "step_encoder.linear1", emb, 4 * e), e);
  internal::RowMatrixXf mish_step = step_feature;
  internal::Mish({mish_step.data(), size_t(mish_step.size())});
  const bool attention = config.conditioning == UnetConditioning::kCrossAttention;
  const int tokens = 1 + config.cond_tokens;  // cross-attention's memory
  internal::RowMatrixXf step_tokens;          // m_0(t), row t
  if (attention) {
    step_tokens = internal::Linear(weights, "tokens.step", step_feature, config.token_dim);
    if (config.cond_dim > 0) {
      const int chunk = config.cond_dim / config.cond_tokens;
      net->token_obs_w =
          internal::GetMatrix(weights, "tokens.obs.weight", config.token_dim, chunk);
      net->token_obs_b = internal::GetVector(weights, "tokens.obs.bias", config.token_dim);
      net->token_position = internal::GetMatrix(weights, "tokens.position",
                                                config.cond_tokens, config.token_dim);
    }
  }

  auto block = [&](const std::string& prefix, int in, int out) {
    net->blocks.push_back(
        internal::GetBlock(weights, config, prefix, in, out, mish_step, step_tokens));
  };
  for (int i = 0; i < levels; ++i) {
    const std::string p = "down." + std::to_string(i);
    block(p + ".res.0", i == 0 ? config.action_dim : d[i - 1], d[i]);
    block(p + ".res.1", d[i], d[i]);
    if (i < levels - 1)
      net->downsample.push_back(
          internal::GetConv(weights, p + ".downsample", d[i], d[i], 3));
  }
  block("mid.0", d.back(), d.back());
  block("mid.1", d.back(), d.back());
  for (int ind = 0; ind < levels - 1; ++ind) {
    const int i = levels - 2 - ind;
    const std::string p = "up." + std::to_string(ind);
    block(p + ".res.0", 2 * d[i + 1], d[i]);
    block(p + ".res.1", d[i], d[i]);
    const auto& w = internal::Get(weights, p + ".upsample.weight", {d[i], d[i], 4});
    const auto& b = internal::Get(weights, p + ".upsample.bias", {d[i]});
    for (int phase : {0, 1})
      net->upsample.push_back(internal::PackUpsample(w, b, d[i], d[i], phase));
  }
  net->final_conv =
      internal::GetConv(weights, "final.conv0", d[0], d[0], config.kernel_size);
  net->final_norm = internal::GetNorm(weights, "final.norm0", d[0]);
  net->final_out = internal::GetConv(weights, "final.out", d[0], config.action_dim, 1);
  net->precision = precision;
  if (precision == WeightPrecision::kHalf) {
    for (internal::Block& b : net->blocks)
      for (internal::PackedGemm* conv : {&b.conv0, &b.conv1, &b.residual}) conv->RoundToHalf();
    for (auto* convs : {&net->downsample, &net->upsample})
      for (internal::PackedGemm& conv : *convs) conv.RoundToHalf();
    net->final_conv.RoundToHalf();
    net->final_out.RoundToHalf();
  }

  impl_ = std::make_unique<Impl>();
  Impl& m = *impl_;
  m.net = net;
  int max_channels = config.action_dim;
  for (const internal::Block& b : net->blocks) {
    if (attention) {
      const int columns = config.attention_heads * tokens;
      m.scores.push_back(internal::PackConv1d(std::vector<float>(size_t(columns) * b.out),
                                              std::vector<float>(columns), b.out, 1));
      m.mix.push_back(internal::PackConv1d(std::vector<float>(size_t(b.out) * columns),
                                           std::span<const float>(b.attention.out_b.data(), b.out),
                                           columns, 1));
    } else {
      m.film_obs.push_back(Eigen::VectorXf::Zero(2 * b.out));  // sample 0
    }
    max_channels = std::max({max_channels, b.in, b.out});
  }
  if (attention) m.attention.assign(size_t(config.horizon) * config.attention_heads * tokens, 0);
  m.margin = size_t(std::max(config.kernel_size / 2, 1)) * max_channels;
  m.stride = m.margin + size_t(max_channels) * config.horizon;
  m.skips.resize(levels);
  m.Reserve(1);
  m.film.assign(2 * max_channels, 0.0f);
  m.mish_obs.assign(config.cond_dim, 0.0f);
}

UnetForward::UnetForward(const UnetForward& other)
    : impl_(std::make_unique<Impl>(*other.impl_)) {}
UnetForward& UnetForward::operator=(const UnetForward& other) {
  if (this != &other) impl_ = std::make_unique<Impl>(*other.impl_);
  return *this;
}
UnetForward::UnetForward(UnetForward&&) noexcept = default;
UnetForward& UnetForward::operator=(UnetForward&&) noexcept = default;
UnetForward::~UnetForward() = default;

const UnetConfig& UnetForward::config() const { return impl_->net->config; }
WeightPrecision UnetForward::precision() const { return impl_->net->precision; }

void UnetForward::SetCondition(std::span<const float> observation) {
  const int cond_dim = impl_->net->config.cond_dim;
  if (static_cast<int>(observation.size()) != cond_dim)
    throw internal::Error("UnetForward::SetCondition: observation has ",
                          observation.size(), " entries; cond_dim = ", cond_dim);
  SetConditions(observation, 1);
}

void UnetForward::SetConditions(std::span<const float> observations, int samples) {
  Impl& m = *impl_;
  const UnetConfig& config = m.net->config;
  if (samples < 1)
    throw internal::Error("UnetForward::SetConditions: samples = ", samples,
                          "; must be >= 1");
  if (observations.size() != size_t(samples) * config.cond_dim)
    throw internal::Error("UnetForward::SetConditions: observations have ",
                          observations.size(), " entries; ", samples,
                          " samples x cond_dim = ", size_t(samples) * config.cond_dim);
  m.Reserve(samples);
  m.samples = samples;
  const size_t dim = config.cond_dim;
  for (int sample = 0; sample < samples; ++sample) {
    const std::span<const float> observation = observations.subspan(sample * dim, dim);
    if (config.conditioning == UnetConditioning::kCrossAttention) {
      m.SetMemory(sample, observation);
      continue;
    }
    std::copy(observation.begin(), observation.end(), m.mish_obs.begin());
    internal::Mish(m.mish_obs);
    const Eigen::Map<const Eigen::VectorXf> mish_obs(m.mish_obs.data(), config.cond_dim);
    for (size_t b = 0; b < m.blocks(); ++b)
      m.film_obs[sample * m.blocks() + b].noalias() = m.net->blocks[b].film_obs_w * mish_obs;
  }
  m.condition_set = true;
}

int UnetForward::samples() const { return impl_->samples; }

void UnetForward::PredictNoise(int t, std::span<const float> x, std::span<float> eps) {
  Impl& m = *impl_;
  const internal::Network& net = *m.net;
  const UnetConfig& config = net.config;
  const std::vector<int>& d = config.down_dims;
  const int levels = static_cast<int>(d.size()), horizon = config.horizon;
  const size_t n = size_t(config.action_dim) * horizon, total = n * m.samples;
  if (x.size() != total || eps.size() != total)
    throw internal::Error("UnetForward::PredictNoise: x has ", x.size(), " and eps ",
                          eps.size(), " entries; samples x horizon x action_dim = ", total);
  if (t < 0 || t >= kNumTrainSteps)
    throw internal::Error("UnetForward::PredictNoise: t = ", t, "; must be in [0, ",
                          kNumTrainSteps, ")");
  if (config.cond_dim > 0 && !m.condition_set)
    throw std::logic_error("UnetForward::PredictNoise: call SetCondition first");

  const internal::PackedGemm::Batch batch = m.Batch();
  float* cur = m.D(m.a);
  float* next = m.D(m.b);
  for (int sample = 0; sample < m.samples; ++sample)
    std::copy_n(x.data() + sample * n, n, cur + sample * m.stride);
  int length = horizon, index = 0;
  for (int i = 0; i < levels; ++i) {
    float* skip = m.D(m.skips[i]);
    m.RunBlock(index++, t, cur, length, next);
    m.RunBlock(index++, t, next, length, skip);
    if (i < levels - 1) {  // window of output l: rows 2l - 1 .. 2l + 1
      net.downsample[i].ApplyWindow(skip, {d[i], 2, 1, length}, length / 2, cur, d[i],
                                    false, batch);
      length /= 2;
    }
  }
  m.RunBlock(index++, t, m.D(m.skips.back()), length, next);
  m.RunBlock(index++, t, next, length, cur);
  float* cat = m.D(m.cat);
  for (int ind = 0; ind < levels - 1; ++ind) {
    const int i = levels - 2 - ind, c = d[i + 1];  // cur and the skip: [length, c]
    const float* skip = m.D(m.skips[i + 1]);
    for (int sample = 0; sample < m.samples; ++sample) {
      const size_t o = sample * m.stride;
      for (int l = 0; l < length; ++l) {
        std::copy_n(cur + o + l * c, c, cat + o + 2 * l * c);
        std::copy_n(skip + o + l * c, c, cat + o + (2 * l + 1) * c);
      }
    }
    m.RunBlock(index++, t, cat, length, next);
    m.RunBlock(index++, t, next, length, cur);
    net.upsample[2 * ind].ApplyWindow(cur, {d[i], 1, 1, length}, length, next, 2 * d[i],
                                      false, batch);
    net.upsample[2 * ind + 1].ApplyWindow(cur, {d[i], 1, 0, length}, length, next + d[i],
                                          2 * d[i], false, batch);
    std::swap(cur, next);
    length *= 2;
  }
  const int pad = config.kernel_size / 2;
  net.final_conv.ApplyWindow(cur, {d[0], 1, pad, horizon}, horizon, next, d[0], false,
                             batch);
  for (int sample = 0; sample < m.samples; ++sample) {
    const std::span<float> features(next + sample * m.stride, size_t(d[0]) * horizon);
    internal::GroupNorm(config.groups, horizon, net.final_norm.gamma, net.final_norm.beta,
                        features);
    internal::Mish(features);
  }
  net.final_out.Apply(next, d[0], horizon, eps.data(), config.action_dim, false,
                      {m.samples, std::ptrdiff_t(m.stride), std::ptrdiff_t(n)});
}

}  // namespace glimpse
