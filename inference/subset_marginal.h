// The per-step marginal over detection outcomes,
//
//   L_t = sum_z O(z | x_t) pi(u_t | x_t, z),   O(z) = prod_{i in z} q_i prod_{i in A \ z} (1 - q_i),
//
// where A is the set of candidates with q_i > 0 (the others are never detected). The
// policy term is read through `log_pi(mask)`, mask = bits of the detected candidates.
//
// Exact: enumerates the 2^|A| subsets in the log domain (shift by the largest log pi,
// and fall back to weighting in logs when the shifted sum underflows).
// Monte Carlo: M draws z_m, candidate i in z_m when U(trajectory, step, m, id_i) < q_i,
// where id_i is the obstacle's identity, so the same draws serve every parameter
// vector (common random numbers). Returns log(mean) corrected for its downward bias by
// the delta method, log Lhat + s^2 / (2 M Lhat^2), and the variance of that estimate,
// s^2 / (M Lhat^2).
#pragma once

#include <cmath>
#include <cstdint>
#include <limits>
#include <span>
#include <vector>

#include "inference/random_stream.h"

namespace glimpse::internal {

struct StepEstimate {
  double log_value = 0.0;
  double variance = 0.0;  // 0 when exact
};

// The number of set bits. std::popcount compiles to a library call without -mpopcnt
// (Debian's baseline), about 4% of the samples of a wide-cone joint fit; the engine
// asks once per step.
inline int CountBits(uint64_t x) {
  x = x - ((x >> 1) & 0x5555555555555555ull);
  x = (x & 0x3333333333333333ull) + ((x >> 2) & 0x3333333333333333ull);
  x = (x + (x >> 4)) & 0x0F0F0F0F0F0F0F0Full;
  return static_cast<int>((x * 0x0101010101010101ull) >> 56);
}

// Terms more than e^-700 below the largest are dropped before exp: they cannot change
// the sum in double precision, and exp's underflow path is slow.
inline constexpr double kNegligibleLog = -700.0;

// Below this the shifted sum is treated as underflowed.
inline constexpr double kUnderflow = 1e-280;

// A positive number held as shift + log(scale), the form a marginal has before its
// final log: a trajectory multiplies its steps' scales and takes one log at the end
// (LogProduct), where a log per step was a tenth of an evaluation. `scale` is in
// (kUnderflow, 2^15] when `shift` is finite; a non-finite shift is the value itself.
struct LogScaled {
  double shift = 0.0;
  double scale = 1.0;
  double log() const { return std::isfinite(shift) ? shift + std::log(scale) : shift; }
};

template <typename LogPi>
LogScaled ExactLogMarginalScaled(std::span<const double> q, uint64_t active, LogPi&& log_pi) {
  if (active == 0) return {log_pi(uint64_t{0}), 1.0};
  double m = -std::numeric_limits<double>::infinity();
  for (uint64_t s = active;; s = (s - 1) & active) {
    m = std::max(m, log_pi(s));
    if (s == 0) break;
  }
  if (!std::isfinite(m)) return {m, 1.0};
  double sum = 0.0;
  for (uint64_t s = active;; s = (s - 1) & active) {
    double w = 1.0;
    for (uint64_t bits = active; bits; bits &= bits - 1) {
      const int i = __builtin_ctzll(bits);
      w *= ((s >> i) & 1u) ? q[i] : 1.0 - q[i];
    }
    const double shifted = log_pi(s) - m;
    if (shifted > kNegligibleLog) sum += w * std::exp(shifted);  // skip exp's slow underflow
    if (s == 0) break;
  }
  if (sum > kUnderflow) return {m, sum};
  // Every subset the weights allow is far below the best one: weigh in logs.
  double best = -std::numeric_limits<double>::infinity();
  std::vector<double> terms;
  for (uint64_t s = active;; s = (s - 1) & active) {
    double lw = log_pi(s);
    for (uint64_t bits = active; bits; bits &= bits - 1) {
      const int i = __builtin_ctzll(bits);
      lw += std::log(((s >> i) & 1u) ? q[i] : 1.0 - q[i]);
    }
    terms.push_back(lw);
    best = std::max(best, lw);
    if (s == 0) break;
  }
  if (!std::isfinite(best)) return {best, 1.0};
  double total = 0.0;
  for (double lw : terms) total += std::exp(lw - best);
  return {best, total};  // total >= 1: the best term is in it
}

template <typename LogPi>
double ExactLogMarginal(std::span<const double> q, uint64_t active, LogPi&& log_pi) {
  return ExactLogMarginalScaled(q, active, log_pi).log();
}

// The sum of many steps' logs, kept as a sum of shifts and a product of scales that is
// renormalised (frexp) whenever it leaves [2^-64, 2^64], so it never under- or
// overflows: one log per trajectory instead of one per step.
class LogProduct {
 public:
  void Add(const LogScaled& v) {
    shift_ += v.shift;
    if (!std::isfinite(v.shift)) return;  // the shift is the value itself
    product_ *= v.scale;
    if (product_ < 0x1p-64 || product_ > 0x1p64) {
      int e = 0;
      product_ = std::frexp(product_, &e);
      exponent_ += e;
    }
  }
  void Add(double log_value) { shift_ += log_value; }
  double log() const {
    if (!std::isfinite(shift_)) return shift_;
    return shift_ + (std::log(product_) + static_cast<double>(exponent_) * 0.6931471805599453);
  }

 private:
  double shift_ = 0.0;
  double product_ = 1.0;
  long exponent_ = 0;
};

// The same sum over the listed `relevant` subsets only (best first; see CachedStep in
// step_cache.h), every unlisted subset having log pi < floor. Each unlisted term is
// then below W e^floor with W = prod_{i in A} max(q_i, 1 - q_i), and there are at most
// 2^|A| of them; the listed sum is returned only when it exceeds that bound by
// e^kDominance (so the omission is below double precision), else NaN and the caller
// enumerates in full.
inline constexpr double kDominance = 40.0;

// How far below a step's best log pi the engine's cache still lists subsets
// (CachedStep in step_cache.h).
inline constexpr double kRelevantWindow = 100.0;

template <typename LogPi>
LogScaled SparseLogMarginalScaled(std::span<const double> q, uint64_t active,
                                  std::span<const uint16_t> relevant, double floor,
                                  LogPi&& log_pi) {
  constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  double shift = kNaN, sum = 0.0;
  for (const uint16_t s : relevant) {
    if (s & ~active) continue;
    double w = 1.0;
    for (uint64_t bits = active; bits; bits &= bits - 1) {
      const int i = __builtin_ctzll(bits);
      w *= ((s >> i) & 1u) ? q[i] : 1.0 - q[i];
    }
    if (w == 0.0) continue;
    const double v = log_pi(uint64_t{s});
    if (std::isnan(shift)) shift = v;  // the largest allowed term: the list is sorted
    const double shifted = v - shift;
    if (shifted > kNegligibleLog) sum += w * std::exp(shifted);
  }
  if (std::isnan(shift) || !(sum > kUnderflow)) return {kNaN, 1.0};
  // Dominance, log(sum) + shift >= floor + log W + |A| log 2 + kDominance, in the
  // linear domain: sum >= W 2^|A| e^(floor - shift + kDominance). In the common case
  // the shift is the step's best log pi, floor + kRelevantWindow up to rounding, and
  // a constant bound saves the exp; it is used only where it is at least as strict
  // as the exact one, shift - floor >= kRelevantWindow - 1e-6. (A restricted cache
  // keeps the floor but may have dropped the best subset: there the shift is lower
  // and the exact bound is needed.)
  double w_max = 1.0;
  int n_active = 0;
  for (uint64_t bits = active; bits; bits &= bits - 1, ++n_active) {
    const int i = __builtin_ctzll(bits);
    w_max *= std::max(q[i], 1.0 - q[i]);
  }
  static const double kBestShiftBound = std::exp(kDominance - kRelevantWindow + 1e-6);
  const double bound = shift - floor >= kRelevantWindow - 1e-6
                           ? kBestShiftBound
                           : std::exp(floor - shift + kDominance);
  // 2^|A| by a shift: std::ldexp is a library call, which took about 8% of the
  // samples of a wide-cone joint fit.
  if (!(sum >= w_max * bound * static_cast<double>(uint64_t{1} << n_active)))
    return {kNaN, 1.0};
  return {shift, sum};
}

template <typename LogPi>
double SparseLogMarginal(std::span<const double> q, uint64_t active,
                         std::span<const uint16_t> relevant, double floor, LogPi&& log_pi) {
  const LogScaled v = SparseLogMarginalScaled(q, active, relevant, floor, log_pi);
  return std::isnan(v.shift) ? v.shift : v.log();
}

template <typename LogPi>
StepEstimate MonteCarloLogMarginal(std::span<const double> q, std::span<const uint32_t> ids,
                                   uint64_t active, int draws, const RandomStream& stream,
                                   uint32_t trajectory, uint32_t step, LogPi&& log_pi) {
  std::vector<double> values(static_cast<size_t>(draws));
  double m = -std::numeric_limits<double>::infinity();
  for (int d = 0; d < draws; ++d) {
    uint64_t mask = 0;
    for (uint64_t bits = active; bits; bits &= bits - 1) {
      const int i = __builtin_ctzll(bits);
      if (stream.Uniform(trajectory, step, static_cast<uint32_t>(d), ids[i]) < q[i])
        mask |= uint64_t{1} << i;
    }
    values[d] = log_pi(mask);
    m = std::max(m, values[d]);
  }
  if (!std::isfinite(m)) return {m, 0.0};
  double mean = 0.0;
  for (double& v : values) mean += (v = std::exp(v - m));
  mean /= draws;
  double ss = 0.0;
  for (double v : values) ss += (v - mean) * (v - mean);
  const double s2 = draws > 1 ? ss / (draws - 1) : 0.0;
  const double rel_var = s2 / (draws * mean * mean);
  return {m + std::log(mean) + 0.5 * rel_var, rel_var};
}

}  // namespace glimpse::internal
