// Tests for inference/subset_marginal.h: the exact marginal against an explicit
// enumeration, and the Monte Carlo marginal against the exact one.
#include "inference/subset_marginal.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include "models/detection.h"

namespace glimpse {
namespace {

using internal::ExactLogMarginal;
using internal::LogProduct;
using internal::LogScaled;
using internal::SparseLogMarginal;
using internal::MonteCarloLogMarginal;

constexpr double kExactRelativeTolerance = 1e-12;
constexpr double kExactAbsoluteTolerance = 1e-12;
// Monte Carlo vs exact, in reported standard errors.
constexpr double kMonteCarloStandardErrors = 4.0;
constexpr int kDraws = 4000;

// log sum_z exp(log O(z) + log pi(z)) over every subset z of all n candidates, written
// out plainly: log O from the definition, log(0) = -inf, a max-shifted log-sum-exp.
double BruteForceLogMarginal(const std::vector<double>& q, const std::vector<double>& log_pi) {
  const size_t n = q.size();
  std::vector<double> terms;
  for (uint64_t z = 0; z < (uint64_t{1} << n); ++z) {
    double log_o = 0.0;
    for (size_t i = 0; i < n; ++i) log_o += std::log(((z >> i) & 1) ? q[i] : 1.0 - q[i]);
    terms.push_back(log_o + log_pi[z]);
  }
  double best = -std::numeric_limits<double>::infinity();
  for (double t : terms) best = std::max(best, t);
  if (!std::isfinite(best)) return best;
  double sum = 0.0;
  for (double t : terms) sum += std::exp(t - best);
  return best + std::log(sum);
}

uint64_t ActiveMask(const std::vector<double>& q) {
  uint64_t active = 0;
  for (size_t i = 0; i < q.size(); ++i) active |= uint64_t{q[i] > 0.0} << i;
  return active;
}

struct Case {
  std::vector<double> q;
  std::vector<double> log_pi;
};

// Random candidates: some never detected (q = 0), some always (q = 1), the rest in
// (0, 1); log pi tables on very different scales.
Case RandomCase(std::mt19937_64& rng, int n, double log_pi_scale) {
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  Case c;
  for (int i = 0; i < n; ++i) {
    const double kind = unit(rng);
    c.q.push_back(kind < 0.2 ? 0.0 : kind < 0.35 ? 1.0 : unit(rng));
  }
  for (uint64_t z = 0; z < (uint64_t{1} << n); ++z)
    c.log_pi.push_back(-log_pi_scale * unit(rng));
  return c;
}

void ExpectExactMatchesBruteForce(const Case& c) {
  const uint64_t active = ActiveMask(c.q);
  const double exact =
      ExactLogMarginal(c.q, active, [&](uint64_t mask) { return c.log_pi[mask]; });
  const double brute = BruteForceLogMarginal(c.q, c.log_pi);
  ASSERT_TRUE(std::isfinite(brute));
  EXPECT_NEAR(exact, brute, kExactAbsoluteTolerance + kExactRelativeTolerance * std::abs(brute));
}

TEST(ExactLogMarginalTest, MatchesBruteForceEnumeration) {
  std::mt19937_64 rng(1);
  for (int trial = 0; trial < 300; ++trial) {
    const int n = 1 + trial % 8;
    ExpectExactMatchesBruteForce(RandomCase(rng, n, 20.0));
  }
}

TEST(ExactLogMarginalTest, MatchesBruteForceWithVeryNegativeLogPi) {
  // log pi down to -1e6: the shifted sum underflows and the log-domain fallback runs.
  std::mt19937_64 rng(2);
  for (int trial = 0; trial < 300; ++trial) {
    const int n = 1 + trial % 8;
    ExpectExactMatchesBruteForce(RandomCase(rng, n, 1e6));
  }
}

TEST(ExactLogMarginalTest, UnderflowFallbackHandCase) {
  // Two candidates; the best subset {0, 1} has weight q0 q1 = 1e-300, every other
  // subset is e^-1000 below it: the shifted sum is 1e-300 < kUnderflow.
  const std::vector<double> q = {1e-150, 1e-150};
  const std::vector<double> log_pi = {-1000.0, -1000.0, -1000.0, 0.0};
  const double exact = ExactLogMarginal(q, 3, [&](uint64_t m) { return log_pi[m]; });
  // log(1e-300 + (1 - 1e-150)^2 e^-1000 + ...) = log(1e-300) since e^-1000 ~ 1e-434.
  EXPECT_NEAR(exact, std::log(1e-300), 1e-9);
  EXPECT_NEAR(exact, BruteForceLogMarginal(q, log_pi), 1e-9);
}

TEST(ExactLogMarginalTest, HandCaseOneCandidate) {
  // q = 0.3: 0.7 pi({}) + 0.3 pi({0}) with pi = e^-1, e^-2.
  const std::vector<double> q = {0.3};
  const std::vector<double> log_pi = {-1.0, -2.0};
  const double exact = ExactLogMarginal(q, 1, [&](uint64_t m) { return log_pi[m]; });
  EXPECT_NEAR(exact, std::log(0.7 * std::exp(-1.0) + 0.3 * std::exp(-2.0)), 1e-15);
}

TEST(ExactLogMarginalTest, NoActiveCandidateIsTheEmptySubset) {
  const std::vector<double> q = {0.0, 0.0};
  const std::vector<double> log_pi = {-3.5, 100.0, 100.0, 100.0};
  EXPECT_EQ(ExactLogMarginal(q, 0, [&](uint64_t m) { return log_pi[m]; }), -3.5);
}

TEST(ExactLogMarginalTest, EveryAllowedSubsetImpossibleGivesMinusInfinity) {
  // q = 1 forces candidate 0 in; the only subset with weight has log pi = -inf.
  const std::vector<double> q = {1.0};
  const double inf = std::numeric_limits<double>::infinity();
  const std::vector<double> log_pi = {0.0, -inf};
  EXPECT_EQ(ExactLogMarginal(q, 1, [&](uint64_t m) { return log_pi[m]; }), -inf);
}

TEST(ExactLogMarginalTest, AgreesWithLogDetectionProbability) {
  // With log pi = 0 on one subset and -inf elsewhere the marginal is log O of that subset.
  const std::vector<double> q = {0.2, 0.9, 0.5};
  const double inf = std::numeric_limits<double>::infinity();
  for (unsigned z = 0; z < 8; ++z) {
    std::vector<double> log_pi(8, -inf);
    log_pi[z] = 0.0;
    EXPECT_NEAR(ExactLogMarginal(q, 7, [&](uint64_t m) { return log_pi[m]; }),
                LogDetectionProbability(q, z), 1e-14);
  }
}

double MonteCarloCase(const Case& c, uint64_t seed, double* variance, int draws = kDraws) {
  std::vector<uint32_t> ids;
  for (size_t i = 0; i < c.q.size(); ++i) ids.push_back(static_cast<uint32_t>(3 * i + 1));
  const RandomStream stream(seed, RandomStream::Purpose::kMarginal);
  const auto e = MonteCarloLogMarginal(c.q, ids, ActiveMask(c.q), draws, stream, 0, 0,
                                       [&](uint64_t mask) { return c.log_pi[mask]; });
  *variance = e.variance;
  return e.log_value;
}

TEST(MonteCarloLogMarginalTest, AgreesWithExactWithinReportedStandardErrors) {
  std::mt19937_64 rng(3);
  for (int trial = 0; trial < 8; ++trial) {
    const Case c = RandomCase(rng, 3 + trial % 4, 3.0);
    const double exact =
        ExactLogMarginal(c.q, ActiveMask(c.q), [&](uint64_t m) { return c.log_pi[m]; });
    double variance = 0.0;
    const double mc = MonteCarloCase(c, 100 + trial, &variance);
    EXPECT_NEAR(mc, exact, kMonteCarloStandardErrors * std::sqrt(variance) + 1e-12)
        << "trial " << trial;
  }
}

TEST(MonteCarloLogMarginalTest, ReportedVarianceMatchesTheSpreadAcrossSeeds) {
  std::mt19937_64 rng(4);
  const Case c = RandomCase(rng, 5, 3.0);
  constexpr int kSeeds = 200;
  double sum = 0.0, sum2 = 0.0, reported = 0.0;
  for (int s = 0; s < kSeeds; ++s) {
    double variance = 0.0;
    const double v = MonteCarloCase(c, 1000 + s, &variance);
    sum += v;
    sum2 += v * v;
    reported += variance;
  }
  const double mean = sum / kSeeds;
  const double empirical = (sum2 - kSeeds * mean * mean) / (kSeeds - 1);
  reported /= kSeeds;
  ASSERT_GT(reported, 0.0);
  // A sample variance over 200 seeds is within ~ +-20% (2 sd) of the truth.
  EXPECT_NEAR(empirical / reported, 1.0, 0.3);
}

// log(mean) underestimates log L by about var / 2 (Jensen); the estimate adds that
// back (the delta method). With few draws the bias is several standard errors of a
// mean over many seeds: the corrected estimate is unbiased within them, the
// uncorrected one (log_value - variance / 2) is not.
TEST(MonteCarloLogMarginalTest, TheDeltaMethodRemovesTheBiasOfLogMean) {
  // One candidate decides: detected (q = 1/2) the action is e^2 times as likely. Per
  // draw the likelihood is 1 or e^-2, so log(mean) of 8 draws is biased by about
  // var / 2 = 0.036, while its skew is 0 and the correction's own error (the fourth
  // moment's, ~3 var^2 / 4) stays near 0.004.
  Case c;
  c.q = {0.5, 0.3, 0.8};
  for (uint64_t z = 0; z < 8; ++z) c.log_pi.push_back((z & 1u) ? 0.0 : -2.0);
  const double exact =
      ExactLogMarginal(c.q, ActiveMask(c.q), [&](uint64_t m) { return c.log_pi[m]; });
  EXPECT_NEAR(exact, std::log(0.5 + 0.5 * std::exp(-2.0)), 1e-14);  // by hand
  constexpr int kFewDraws = 8, kSeeds = 10000;
  double corrected = 0.0, uncorrected = 0.0, sum2 = 0.0;
  for (int s = 0; s < kSeeds; ++s) {
    double variance = 0.0;
    const double v = MonteCarloCase(c, 5000 + s, &variance, kFewDraws);
    corrected += v;
    uncorrected += v - 0.5 * variance;
    sum2 += v * v;
  }
  corrected /= kSeeds;
  uncorrected /= kSeeds;
  const double spread = std::sqrt((sum2 / kSeeds - corrected * corrected) * kSeeds / (kSeeds - 1));
  const double tolerance = 4.0 * spread / std::sqrt(static_cast<double>(kSeeds));
  EXPECT_NEAR(corrected, exact, tolerance);
  EXPECT_GT(std::abs(uncorrected - exact), tolerance);  // the bias the correction removes
}

TEST(MonteCarloLogMarginalTest, DrawsAreCommonAcrossProbabilities) {
  // The same draws serve every q: raising one candidate's q can only add it to draws,
  // so with log pi increasing in that candidate the sample mean cannot decrease. The
  // bias correction (half the reported variance) is taken off to compare the means.
  const std::vector<uint32_t> ids = {5, 9};
  const std::vector<double> log_pi = {-3.0, -1.0, -3.0, -1.0};  // candidate 0 helps
  const RandomStream stream(8, RandomStream::Purpose::kMarginal);
  double previous = -std::numeric_limits<double>::infinity();
  for (double q0 = 0.05; q0 < 1.0; q0 += 0.05) {
    const std::vector<double> q = {q0, 0.5};
    const auto e = MonteCarloLogMarginal(q, ids, 3, 256, stream, 2, 17,
                                         [&](uint64_t m) { return log_pi[m]; });
    const double log_mean = e.log_value - 0.5 * e.variance;
    EXPECT_GE(log_mean, previous - 1e-12) << "q0 " << q0;
    previous = log_mean;
  }
}

// Obstacle ids have a word of their own in the draw's address: ids 1 and 4097 (equal
// in their low 12 bits) must get independent draws. Here only "0 detected, 1 not"
// explains the action; independent draws give it probability 0.25, aliased ones never.
TEST(MonteCarloLogMarginalTest, ObstacleIdsAbove4096HaveTheirOwnDraws) {
  const std::vector<double> q = {0.5, 0.5};
  const double inf = std::numeric_limits<double>::infinity();
  const std::vector<double> log_pi = {-inf, 0.0, -inf, -inf};
  const RandomStream stream(8, RandomStream::Purpose::kMarginal);
  for (const std::vector<uint32_t>& ids : {std::vector<uint32_t>{1, 2}, std::vector<uint32_t>{1, 4097}}) {
    const auto e = MonteCarloLogMarginal(q, ids, 3, kDraws, stream, 0, 0,
                                         [&](uint64_t m) { return log_pi[m]; });
    ASSERT_TRUE(std::isfinite(e.log_value)) << "ids " << ids[0] << ", " << ids[1];
    EXPECT_NEAR(e.log_value, std::log(0.25), kMonteCarloStandardErrors * std::sqrt(e.variance))
        << "ids " << ids[0] << ", " << ids[1];
  }
}

// The relevant list as the engine's cache builds it: subsets within kRelevantWindow of
// the table's best, best first; the floor is best - kRelevantWindow.
std::vector<uint16_t> RelevantList(const std::vector<double>& log_pi, double* floor) {
  const double best = *std::max_element(log_pi.begin(), log_pi.end());
  *floor = best - internal::kRelevantWindow;
  std::vector<uint16_t> relevant;
  for (size_t z = 0; z < log_pi.size(); ++z)
    if (log_pi[z] >= *floor) relevant.push_back(static_cast<uint16_t>(z));
  std::stable_sort(relevant.begin(), relevant.end(),
                   [&](uint16_t a, uint16_t b) { return log_pi[a] > log_pi[b]; });
  return relevant;
}

// The dominance test written out in logs, as the definition states it: the listed sum
// must exceed the bound on everything left out, floor + log W + |A| log 2, by
// kDominance nats.
bool ListedSumDominates(const Case& c, uint64_t active, const std::vector<uint16_t>& relevant,
                        double floor) {
  std::vector<double> terms;
  for (uint16_t z : relevant) {
    if (z & ~active) continue;
    double lw = c.log_pi[z];
    for (size_t i = 0; i < c.q.size(); ++i)
      if ((active >> i) & 1u) lw += std::log(((z >> i) & 1u) ? c.q[i] : 1.0 - c.q[i]);
    if (std::isfinite(lw)) terms.push_back(lw);
  }
  if (terms.empty()) return false;
  const double best = *std::max_element(terms.begin(), terms.end());
  double sum = 0.0;
  for (double t : terms) sum += std::exp(t - best);
  double bound = floor;
  int n = 0;
  for (size_t i = 0; i < c.q.size(); ++i)
    if ((active >> i) & 1u) bound += std::log(std::max(c.q[i], 1.0 - c.q[i])), ++n;
  bound += n * std::log(2.0);
  return best + std::log(sum) >= bound + internal::kDominance;
}

// Runs the sparse marginal on `relevant` and holds it to the definition: when the
// listed sum dominates it answers, exactly (brute force); otherwise it refuses.
// Returns whether it answered.
bool ExpectSparseExactOrRefused(const Case& c, const std::vector<uint16_t>& relevant,
                                double floor, int trial) {
  const uint64_t active = ActiveMask(c.q);
  const double sparse = SparseLogMarginal(c.q, active, relevant, floor,
                                          [&](uint64_t m) { return c.log_pi[m]; });
  const bool dominates = ListedSumDominates(c, active, relevant, floor);
  if (std::isnan(sparse)) {
    EXPECT_FALSE(dominates) << "trial " << trial << ": refused a dominating list";
    return false;
  }
  EXPECT_TRUE(dominates) << "trial " << trial << ": answered without dominance";
  const double brute = BruteForceLogMarginal(c.q, c.log_pi);
  EXPECT_NEAR(sparse, brute, kExactAbsoluteTolerance + kExactRelativeTolerance * std::abs(brute))
      << "trial " << trial;
  return true;
}

TEST(SparseLogMarginalTest, AnswersExactlyWhenTheListedSubsetsDominateAndOnlyThen) {
  // Sharp tables (log pi spread over 600 nats) leave few subsets listed; some q are 0,
  // so the best subset is sometimes not allowed and the general bound is used.
  std::mt19937_64 rng(11);
  int answered = 0, refused = 0, first_not_best = 0;
  for (int trial = 0; trial < 2000; ++trial) {
    const Case c = RandomCase(rng, 1 + trial % 8, trial % 3 == 0 ? 60.0 : 600.0);
    double floor = 0.0;
    const std::vector<uint16_t> relevant = RelevantList(c.log_pi, &floor);
    if (!ExpectSparseExactOrRefused(c, relevant, floor, trial)) {
      ++refused;
      continue;
    }
    ++answered;
    if (relevant[0] & ~ActiveMask(c.q)) ++first_not_best;
  }
  // Both outcomes and both bounds were exercised.
  EXPECT_GT(answered, 500);
  EXPECT_GT(refused, 50);
  EXPECT_GT(first_not_best, 20);
}

// A restricted engine (RestrictStepCache) drops candidates that cannot be detected in
// its box, with every listed subset that uses them, and keeps the floor: the first
// listed term may then be far below the one the floor was set from, and the bound on
// what is left out must use it.
TEST(SparseLogMarginalTest, AlsoWhenARestrictionDroppedTheBestSubset) {
  std::mt19937_64 rng(14);
  int answered = 0, refused = 0, best_dropped = 0;
  for (int trial = 0; trial < 3000; ++trial) {
    Case c = RandomCase(rng, 2 + trial % 7, trial % 2 == 0 ? 30.0 : 300.0);
    double floor = 0.0;
    const std::vector<uint16_t> full = RelevantList(c.log_pi, &floor);
    const uint16_t dropped = static_cast<uint16_t>(full[0] & -full[0]);  // one of the best's
    if (dropped == 0) continue;  // the best subset is empty: nothing of it to drop
    c.q[__builtin_ctz(dropped)] = 0.0;  // never detected in the smaller box
    std::vector<uint16_t> relevant;
    for (uint16_t z : full)
      if (!(z & dropped)) relevant.push_back(z);
    if (relevant.empty()) continue;
    ++best_dropped;
    ++(ExpectSparseExactOrRefused(c, relevant, floor, trial) ? answered : refused);
  }
  EXPECT_GT(best_dropped, 1000);
  EXPECT_GT(answered, 100);
  EXPECT_GT(refused, 100);
}

TEST(LogProductTest, EqualsTheSumOfTheLogsThroughRenormalisation) {
  // Scales from 1e-270 to 3e4: a product of a few thousand would under- or overflow
  // many times over without the renormalisation.
  std::mt19937_64 rng(12);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  LogProduct product;
  long double reference = 0.0L;
  for (int k = 0; k < 5000; ++k) {
    const double scale = k % 7 == 0 ? std::exp(-620.0 * unit(rng)) : 3e4 * unit(rng) + 1e-3;
    const LogScaled v{-50.0 * unit(rng), scale};
    product.Add(v);
    reference += static_cast<long double>(v.shift) + std::log(static_cast<long double>(scale));
    if (k % 3 == 0) {
      const double plain = -2.0 * unit(rng);
      product.Add(plain);
      reference += plain;
    }
  }
  EXPECT_NEAR(product.log(), static_cast<double>(reference), 1e-9 * std::abs(static_cast<double>(reference)));
}

TEST(LogProductTest, AnImpossibleStepMakesTheProductImpossible) {
  LogProduct product;
  product.Add(LogScaled{-3.0, 2.0});
  product.Add(LogScaled{-std::numeric_limits<double>::infinity(), 1.0});
  product.Add(LogScaled{1.0, 1e-200});
  EXPECT_EQ(product.log(), -std::numeric_limits<double>::infinity());
  EXPECT_EQ((LogScaled{-std::numeric_limits<double>::infinity(), 1.0}.log()),
            -std::numeric_limits<double>::infinity());
}

TEST(CountBitsTest, AgreesWithStdPopcount) {
  std::mt19937_64 rng(13);
  for (uint64_t x : {uint64_t{0}, ~uint64_t{0}, uint64_t{1} << 63, uint64_t{0x8001}})
    EXPECT_EQ(internal::CountBits(x), std::popcount(x)) << x;
  for (int trial = 0; trial < 10000; ++trial) {
    const uint64_t x = rng() & rng();  // sparser words as well
    ASSERT_EQ(internal::CountBits(x), std::popcount(x)) << x;
  }
}

}  // namespace
}  // namespace glimpse
