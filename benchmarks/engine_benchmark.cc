// Speed of the foundation on the paper's data (paper-obs-1, 500 trajectories, seed 1):
//   BM_Simulate500       simulating the 500 trajectories (target: < 2 s on 2 cores)
//   BM_EngineSetup500    building the likelihood engine's per-dataset cache
//   BM_Likelihood500     one exact log-likelihood evaluation over the 500 trajectories
//   BM_CemFit500         a whole CEM fit of (r_obs, theta_obs), engine setup included
//                        (target: < 10 s, at least 500 evaluations)
//
//   build/benchmarks/engine_benchmark --benchmark_repetitions=3
//       --benchmark_report_aggregates_only=true   (one command line)
// Quote the medians. Counters: evaluations (CEM), steps (per dataset).
#include <benchmark/benchmark.h>

#include <memory>

#include "estimators/observation_fit.h"
#include "inference/simulator.h"

namespace glimpse {
namespace {

constexpr int kTrajectories = 500;

Scenario BenchScenario() {
  Scenario s = MakeScenario("paper-obs-1");
  s.trajectories = kTrajectories;
  return s;
}

std::shared_ptr<const Dataset> BenchData() {
  static const auto data = [] {
    SimulationOptions options;
    options.seed = 1;
    return std::make_shared<const Dataset>(
        SimulateScenario(BenchScenario(), PaperAgentModel(), options));
  }();
  return data;
}

// The box FitObservationModel uses for (r_obs, theta_obs) with p_obs fixed.
void DefaultBox(std::vector<double>* lower, std::vector<double>* upper) {
  const auto specs = PaperAgentModel().observation->parameters();
  *lower = {specs[0].lower, specs[1].lower, 0.75};
  *upper = {specs[0].upper, specs[1].upper, 0.75};
}

void BM_Simulate500(benchmark::State& state) {
  const Scenario scenario = BenchScenario();
  const AgentModel model = PaperAgentModel();
  for (auto _ : state) {
    SimulationOptions options;
    options.seed = 1;
    benchmark::DoNotOptimize(SimulateScenario(scenario, model, options));
  }
  state.counters["steps"] = static_cast<double>(BenchData()->num_steps());
}
BENCHMARK(BM_Simulate500)->Unit(benchmark::kMillisecond)->Iterations(1);

void BM_EngineSetup500(benchmark::State& state) {
  const auto data = BenchData();
  std::vector<double> lower, upper;
  DefaultBox(&lower, &upper);
  for (auto _ : state) {
    TrajectoryLikelihood engine(data, PaperAgentModel(), lower, upper, {});
    benchmark::DoNotOptimize(engine.cache().steps.size());
  }
}
BENCHMARK(BM_EngineSetup500)->Unit(benchmark::kMillisecond)->Iterations(1);

void BM_Likelihood500(benchmark::State& state) {
  const auto data = BenchData();
  std::vector<double> lower, upper;
  DefaultBox(&lower, &upper);
  const TrajectoryLikelihood engine(data, PaperAgentModel(), lower, upper, {});
  const std::vector<double> params = {55.0, 0.392, 0.75};
  for (auto _ : state) benchmark::DoNotOptimize(engine.Evaluate(params).log_likelihood);
  state.counters["steps"] = static_cast<double>(data->num_steps());
}
BENCHMARK(BM_Likelihood500)->Unit(benchmark::kMillisecond);

void BM_CemFit500(benchmark::State& state) {
  const auto data = BenchData();
  int evaluations = 0;
  for (auto _ : state) {
    FitOptions options;
    options.estimator_options.seed = 1;
    const FitResult fit = FitObservationModel(data, PaperAgentModel(), options);
    evaluations = fit.estimate.summary.evaluations;
  }
  state.counters["evaluations"] = evaluations;
}
BENCHMARK(BM_CemFit500)->Unit(benchmark::kMillisecond)->Iterations(1);

}  // namespace
}  // namespace glimpse

BENCHMARK_MAIN();
