// Speed of the diffusion policy at the default network ((64, 128, 256), kernel 5,
// horizon 16, 2 observation frames of 5 obstacles: cond_dim 56), one thread:
//   BM_Decision/hybrid   one control decision with the paper's 10 DDIM + 10 DDPM steps,
//                        batch 1: encode, 20 forward passes, unnormalise (target < 10 ms)
//   BM_Decision/ddim10   the same with 10 DDIM steps
//   BM_Decision/ddpm100  the same with 100 DDPM steps
//   BM_Decision/hybrid_cross_attention  hybrid with the cross-attention conditioning
//                        (4 heads, one 64-wide token a frame and one for the step)
//   BM_Decision/*_half   the same with the convolution weights in half precision
//                        (rollout --weights half: half the bytes a pass reads)
//   BM_DecisionBatch/B   hybrid decisions of B roll-outs planned as one batch, as
//                        rollout --batch B runs them (decisions_per_second)
//   BM_Rollouts/B/T      8 roll-outs in batches of B on T threads (decisions_per_second)
//   BM_ForwardPass       one Eigen forward pass (and /cross_attention, /film_half)
//   BM_SetCondition      the once-a-decision observation terms (and /cross_attention)
//   BM_TorchForwardPass  one LibTorch forward pass, batch 1, for comparison
//   BM_TrainingStep      one AdamW step of LibTorch at batch 256, /threads/heap/blas:
//                        1 or 2 threads (2: the training default on this machine); heap
//                        0 with glibc's default allocator settings, 1 with the trainer's
//                        KeepFreedMemoryForReuse (heap_reuse.h). That call cannot be
//                        undone, so every heap-0 variant is registered, and runs, first.
//                        blas 0 with OpenBLAS's default pool, 1 with one BLAS thread as
//                        the trainer sets it (blas_threads.h).
// The weights are random: the cost does not depend on their values.
//
//   build/benchmarks/diffusion_policy_benchmark --benchmark_repetitions=5
//       --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>
#include <torch/torch.h>

#include <cmath>
#include <random>

#include "inference/policy_rollout.h"
#include "models/diffusion/diffusion_policy.h"
#include "models/scenario.h"
#include "models/diffusion/torch/blas_threads.h"
#include "models/diffusion/torch/heap_reuse.h"
#include "models/diffusion/torch/unet_module.h"

namespace glimpse {
namespace {

DiffusionModel DefaultModel(UnetConditioning conditioning) {
  DiffusionModel m;
  m.unet.cond_dim = m.observation.cond_dim();
  m.unet.conditioning = conditioning;
  if (conditioning == UnetConditioning::kCrossAttention)
    m.unet.cond_tokens = m.observation.observation_steps;
  m.normalizer = ActionNormalizer({-2, -2, -0.2}, {2, 2, 0.2});
  torch::manual_seed(1);
  UnetModule net(m.unet);
  m.weights = ExportWeights(*net);
  return m;
}

const DiffusionModel& Model() {
  static const DiffusionModel model = DefaultModel(UnetConditioning::kFilm);
  return model;
}

const DiffusionModel& CrossAttentionModel() {
  static const DiffusionModel model = DefaultModel(UnetConditioning::kCrossAttention);
  return model;
}

std::vector<ObservationFrame> History() {
  std::vector<ObservationFrame> h(2);
  for (int i = 0; i < 2; ++i) {
    h[i].state.position = Vec2(100 + i, 100);
    h[i].goal = Vec2(600, 400);
    h[i].detected = {{Vec2(150, 110), 10.0}, {Vec2(140, 80), 10.0}};
  }
  return h;
}

// The standard normal draws of `decisions` decisions, seeded.
std::vector<float> Normals(const DiffusionPolicy& policy, size_t decisions) {
  std::vector<float> normals(decisions * policy.NormalsPerDecision());
  std::mt19937 rng(1);
  std::normal_distribution<float> normal;
  for (float& z : normals) z = normal(rng);
  return normals;
}

void BM_Decision(benchmark::State& state, const std::string& sampler,
                 const DiffusionModel& (*model)(),
                 WeightPrecision precision = WeightPrecision::kFloat) {
  torch::set_num_threads(1);
  DiffusionPolicy policy(model(), sampler, 0, 1.0, 1, DiffusionPolicy::Consensus::kMedoid,
                         precision);
  const std::vector<ObservationFrame> history = History();
  const std::vector<float> normals = Normals(policy, 1);
  std::vector<float> actions(policy.ActionsSize());
  for (auto _ : state) {
    policy.Plan(history, normals, actions);
    benchmark::DoNotOptimize(actions.data());
  }
  state.counters["passes"] = static_cast<double>(policy.plan().size());
}
BENCHMARK_CAPTURE(BM_Decision, hybrid, std::string("hybrid"), &Model)
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Decision, ddim10, std::string("ddim-10"), &Model)
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Decision, ddpm100, std::string("ddpm"), &Model)
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Decision, hybrid_cross_attention, std::string("hybrid"),
                  &CrossAttentionModel)
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Decision, hybrid_half, std::string("hybrid"), &Model,
                  WeightPrecision::kHalf)
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Decision, ddim10_half, std::string("ddim-10"), &Model,
                  WeightPrecision::kHalf)
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Decision, ddpm100_half, std::string("ddpm"), &Model,
                  WeightPrecision::kHalf)
    ->Unit(benchmark::kMillisecond);

// Decisions of state.range(0) roll-outs planned as one batch (PlanBatch, as rollout
// runs them): the time per decision is the iteration time over the batch; the counter
// `decisions_per_second` says it directly.
void BM_DecisionBatch(benchmark::State& state) {
  torch::set_num_threads(1);
  DiffusionPolicy policy(Model(), "hybrid");
  const size_t batch = static_cast<size_t>(state.range(0));
  const std::vector<ObservationFrame> history = History();
  const std::vector<std::span<const ObservationFrame>> histories(batch, history);
  const std::vector<float> normals = Normals(policy, batch);
  std::vector<float> actions(batch * policy.ActionsSize());
  for (auto _ : state) {
    policy.PlanBatch(histories, normals, actions);
    benchmark::DoNotOptimize(actions.data());
  }
  state.counters["decisions_per_second"] = benchmark::Counter(
      static_cast<double>(state.iterations() * batch), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_DecisionBatch)->Arg(1)->Arg(4)->Arg(8)->Arg(16)->Unit(benchmark::kMillisecond);

// Roll-outs as `glimpse rollout` runs them (CompareWithReference: 8 paper-policy
// layouts of 200 steps, one executed action, the hybrid sampler; the random network
// never reaches the goal, so every layout takes 50 decisions), /batch/threads: what the
// batch buys once two threads share the memory bus. Counter: decisions a second.
void BM_Rollouts(benchmark::State& state) {
  torch::set_num_threads(1);
  DiffusionModel model = Model();
  model.policy.executed_actions = 1;
  const DiffusionPolicy policy(model, "hybrid");
  Scenario scenario = MakeScenario("paper-policy");
  scenario.max_steps = 200;
  RolloutOptions options;
  options.trajectories = 8;
  options.batch = static_cast<int>(state.range(0));
  options.threads = static_cast<int>(state.range(1));
  double decisions = 0;
  for (auto _ : state) {
    const PolicyComparison c = CompareWithReference(scenario, policy, options);
    benchmark::DoNotOptimize(c.frechet_mean);
    // One decision an executed action of action_stride steps, counted from the
    // roll-outs themselves (50 a layout while none reaches the goal).
    for (const Trajectory& t : c.learned_trajectories)
      decisions += std::ceil(static_cast<double>(t.states.size() - 1) /
                             model.policy.action_stride);
  }
  state.counters["decisions_per_second"] =
      benchmark::Counter(decisions, benchmark::Counter::kIsRate);
}
BENCHMARK(BM_Rollouts)
    ->ArgsProduct({{1, 8}, {1, 2}})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->Iterations(1);

void BM_ForwardPass(benchmark::State& state, const DiffusionModel& (*model)(),
                    WeightPrecision precision = WeightPrecision::kFloat) {
  UnetForward net(model().unet, model().weights, precision);
  std::vector<float> cond(model().unet.cond_dim, 0.1f), x(48, 0.2f), eps(48);
  net.SetCondition(cond);
  for (auto _ : state) {
    net.PredictNoise(50, x, eps);
    benchmark::DoNotOptimize(eps.data());
  }
}
BENCHMARK_CAPTURE(BM_ForwardPass, film, &Model)->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_ForwardPass, cross_attention, &CrossAttentionModel)
    ->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_ForwardPass, film_half, &Model, WeightPrecision::kHalf)
    ->Unit(benchmark::kMicrosecond);

void BM_SetCondition(benchmark::State& state, const DiffusionModel& (*model)()) {
  UnetForward net(model().unet, model().weights);
  std::vector<float> cond(model().unet.cond_dim, 0.1f);
  for (auto _ : state) {
    net.SetCondition(cond);
    benchmark::ClobberMemory();
  }
}
BENCHMARK_CAPTURE(BM_SetCondition, film, &Model)->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_SetCondition, cross_attention, &CrossAttentionModel)
    ->Unit(benchmark::kMicrosecond);

void BM_TorchForwardPass(benchmark::State& state) {
  torch::set_num_threads(1);
  torch::NoGradGuard no_grad;
  UnetModule net(Model().unet);
  net->eval();
  const torch::Tensor x = torch::randn({1, 16, 3}), cond = torch::randn({1, Model().unet.cond_dim});
  const torch::Tensor t = torch::full({1}, 50, torch::kLong);
  for (auto _ : state) benchmark::DoNotOptimize(net->forward(x, t, cond));
}
BENCHMARK(BM_TorchForwardPass)->Unit(benchmark::kMicrosecond);

void BM_TrainingStep(benchmark::State& state, const DiffusionModel& (*model)()) {
  torch::set_num_threads(static_cast<int>(state.range(0)));
  if (state.range(1) == 1 && !KeepFreedMemoryForReuse()) state.SkipWithError("mallopt refused");
  static const int default_pool = OpenBlasThreads();
  if (state.range(2) == 1 && default_pool == 0) state.SkipWithError("the BLAS is not OpenBLAS");
  if (default_pool > 0) SetOpenBlasThreads(state.range(2) == 1 ? 1 : default_pool);
  UnetModule net(model().unet);
  torch::optim::AdamW optimizer(net->parameters(), torch::optim::AdamWOptions(1e-4));
  const torch::Tensor x = torch::randn({256, 16, 3}), cond = torch::randn({256, Model().unet.cond_dim});
  const torch::Tensor t = torch::randint(100, {256}, torch::kLong), eps = torch::randn({256, 16, 3});
  for (auto _ : state) {
    optimizer.zero_grad();
    torch::Tensor loss = torch::mse_loss(net->forward(x, t, cond), eps);
    loss.backward();
    optimizer.step();
  }
}
void DefaultHeap(benchmark::internal::Benchmark* b) {
  b->Args({1, 0, 0})->Args({2, 0, 0})->Unit(benchmark::kMillisecond)->UseRealTime();
}
void KeptHeap(benchmark::internal::Benchmark* b) {
  for (int blas : {0, 1}) b->Args({1, 1, blas})->Args({2, 1, blas});
  b->Unit(benchmark::kMillisecond)->UseRealTime();
}
BENCHMARK_CAPTURE(BM_TrainingStep, film, &Model)->Apply(DefaultHeap);
BENCHMARK_CAPTURE(BM_TrainingStep, cross_attention, &CrossAttentionModel)->Apply(DefaultHeap);
BENCHMARK_CAPTURE(BM_TrainingStep, film, &Model)->Apply(KeptHeap);
BENCHMARK_CAPTURE(BM_TrainingStep, cross_attention, &CrossAttentionModel)->Apply(KeptHeap);

}  // namespace
}  // namespace glimpse

BENCHMARK_MAIN();
