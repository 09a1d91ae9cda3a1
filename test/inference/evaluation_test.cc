// EvaluateEstimate (inference/evaluation.h): regeneration on the dataset's own layouts,
// against facts that do not depend on the draws: with every obstacle in view noticed
// (p_obs = 1) and no action noise the regeneration at the truth is the original; with
// p_obs < 1 the draws are fresh, even with the dataset's own seed; the figures do not
// depend on the thread count.
#include "inference/evaluation.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "test/inference/small_paper_dataset.h"

namespace glimpse {
namespace {

constexpr uint64_t kDataSeed = 3;

Dataset Data(double p_obs) {
  return testing::SimulateSmallPaperDataset({.r_obs = 50.0, .theta_obs = 0.5, .p_obs = p_obs,
                                             .trajectories = 8, .max_steps = 1500,
                                             .seed = kDataSeed});
}

EvaluationResult Evaluate(const Dataset& data, std::vector<double> params, uint64_t seed,
                          int threads = 1) {
  EvaluationOptions options;
  options.seed = seed;
  options.threads = threads;
  return EvaluateEstimate(data, PaperAgentModel(), params, options);
}

TEST(EvaluationTest, WithNothingLeftToChanceTheTruthRegeneratesTheOriginals) {
  const Dataset data = Data(1.0);
  const EvaluationResult r = Evaluate(data, {50.0, 0.5, 1.0}, 17);
  ASSERT_EQ(r.per_trajectory.size(), data.trajectories.size());
  for (double f : r.per_trajectory) EXPECT_EQ(f, 0.0);
  // A smaller cone reacts later: the regenerations differ.
  EXPECT_GT(Evaluate(data, {25.0, 0.5, 1.0}, 17).mean, 0.5);
}

TEST(EvaluationTest, DrawsAreFreshEvenWithTheDatasetsOwnSeed) {
  const Dataset data = Data(0.5);
  const EvaluationResult same_seed = Evaluate(data, {50.0, 0.5, 0.5}, kDataSeed);
  EXPECT_GT(same_seed.mean, 0.0);
  int differ = 0;
  for (double f : same_seed.per_trajectory) differ += f > 0.0;
  EXPECT_GE(differ, 6) << "of 8 trajectories";
}

TEST(EvaluationTest, MeanAndStdSummariseThePerTrajectoryDistances) {
  const Dataset data = Data(0.5);
  const EvaluationResult r = Evaluate(data, {50.0, 0.5, 0.5}, 5);
  double sum = 0.0, ss = 0.0;
  for (double f : r.per_trajectory) sum += f;
  const double mean = sum / r.per_trajectory.size();
  for (double f : r.per_trajectory) ss += (f - mean) * (f - mean);
  EXPECT_DOUBLE_EQ(r.mean, mean);
  EXPECT_DOUBLE_EQ(r.std, std::sqrt(ss / r.per_trajectory.size()));
}

TEST(EvaluationTest, ThreadCountChangesNothingAndSeedsDo) {
  const Dataset data = Data(0.5);
  const EvaluationResult one = Evaluate(data, {50.0, 0.5, 0.5}, 9, 1);
  const EvaluationResult two = Evaluate(data, {50.0, 0.5, 0.5}, 9, 2);
  EXPECT_EQ(one.per_trajectory, two.per_trajectory);
  EXPECT_NE(Evaluate(data, {50.0, 0.5, 0.5}, 10).per_trajectory, one.per_trajectory);
}

TEST(EvaluationTest, RejectsAnEmptyDatasetAndBadParameters) {
  Dataset empty = Data(0.5);
  empty.trajectories.clear();
  EXPECT_THROW(Evaluate(empty, {50.0, 0.5, 0.5}, 1), std::invalid_argument);
  EXPECT_THROW(Evaluate(Data(0.5), {-5.0, 0.5, 0.5}, 1), std::invalid_argument);
  EXPECT_THROW(Evaluate(Data(0.5), {50.0, 0.5, std::nan("")}, 1), std::invalid_argument);
}

}  // namespace
}  // namespace glimpse
