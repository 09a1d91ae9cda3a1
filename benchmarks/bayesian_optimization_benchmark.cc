// Per-iteration overhead of GP Bayesian optimisation, the objective excluded: fitting
// the GP hyperparameters (8 random starts, L-BFGS from the best 2) and choosing the
// next point (2000 candidates, 3 refined by compass search, the recommendation
// refined) with 100 observations in 3 dimensions (target: < 50 ms on 2 cores).
//   BM_BoIterationCold   a fresh GP: no warm start
//   BM_BoIterationWarm   warm-started from a fit of the same points: a lower bound of
//                        the loop's cost, where each iteration adds a point
//
//   build/benchmarks/bayesian_optimization_benchmark --benchmark_repetitions=5
//       --benchmark_report_aggregates_only=true          (one command line)
// Quote the medians.
#include <benchmark/benchmark.h>

#include <cmath>

#include "estimators/bayesian_optimization.h"
#include "estimators/bayesian_optimization_proposal.h"
#include "estimators/gaussian_process.h"
#include "inference/random_stream.h"

namespace glimpse {
namespace {

constexpr int kObservations = 100;
constexpr int kDim = 3;
constexpr uint64_t kSeed = 1;

struct Data {
  Eigen::MatrixXd x;
  Eigen::VectorXd y, noise_var;
};

// A smooth 3-D function with one broad peak and some ripple, on a Latin hypercube.
const Data& BenchData() {
  static const Data data = [] {
    const RandomStream rng(kSeed, RandomStream::Purpose::kEstimator);
    Data d;
    d.x = internal::LatinHypercube(rng, 7, 0, kObservations, kDim);
    d.y.resize(kObservations);
    for (int i = 0; i < kObservations; ++i) {
      const Eigen::Vector3d u = d.x.row(i).transpose();
      d.y(i) = -10.0 * (u - Eigen::Vector3d(0.3, 0.6, 0.5)).squaredNorm() +
               0.3 * std::sin(8.0 * u(0)) * std::cos(5.0 * u(1));
    }
    d.noise_var = Eigen::VectorXd::Zero(kObservations);
    return d;
  }();
  return data;
}

GaussianProcess MakeGp(const BayesianOptimization::Options& o) {
  GaussianProcess::Options g;
  g.seed = kSeed;
  g.starts = o.hyperparameter_starts;
  g.local_searches = o.hyperparameter_searches;
  return GaussianProcess(g);
}

void BM_BoIterationCold(benchmark::State& state) {
  const Data& data = BenchData();
  const BayesianOptimization::Options o;
  const RandomStream rng(kSeed, RandomStream::Purpose::kEstimator);
  uint32_t iteration = 0;
  for (auto _ : state) {
    GaussianProcess gp = MakeGp(o);
    auto p = internal::ProposeNext(o, rng, iteration++, data.x, data.y, data.noise_var,
                                   nullptr, &gp);
    benchmark::DoNotOptimize(p);
  }
}
BENCHMARK(BM_BoIterationCold)->Unit(benchmark::kMillisecond);

void BM_BoIterationWarm(benchmark::State& state) {
  const Data& data = BenchData();
  const BayesianOptimization::Options o;
  const RandomStream rng(kSeed, RandomStream::Purpose::kEstimator);
  GaussianProcess gp = MakeGp(o);
  auto previous =
      internal::ProposeNext(o, rng, 0, data.x, data.y, data.noise_var, nullptr, &gp);
  uint32_t iteration = 1;
  for (auto _ : state) {
    auto p = internal::ProposeNext(o, rng, iteration++, data.x, data.y, data.noise_var,
                                   &previous->recommendation, &gp);
    benchmark::DoNotOptimize(p);
  }
}
BENCHMARK(BM_BoIterationWarm)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace glimpse

BENCHMARK_MAIN();
