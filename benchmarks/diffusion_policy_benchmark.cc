// Speed of the diffusion policy at the default network ((64, 128, 256), kernel 5,
// horizon 16, 2 observation frames of 5 obstacles: cond_dim 56), one thread:
//   BM_Decision/hybrid   one control decision with the paper's 10 DDIM + 10 DDPM steps,
//                        batch 1: encode, 20 forward passes, unnormalise (target < 10 ms)
//   BM_Decision/ddim10   the same with 10 DDIM steps
//   BM_Decision/ddpm100  the same with 100 DDPM steps
//   BM_ForwardPass       one Eigen forward pass
//   BM_TorchForwardPass  one LibTorch forward pass, batch 1, for comparison
//   BM_TrainingStep      one AdamW step of LibTorch at batch 256 (threads as given by
//                        --threads, default 2: the training default on this machine)
// The weights are random: the cost does not depend on their values.
//
//   build/benchmarks/diffusion_policy_benchmark --benchmark_repetitions=5
//       --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>
#include <torch/torch.h>

#include <random>

#include "models/diffusion/diffusion_policy.h"
#include "models/diffusion/torch/unet_module.h"

namespace glimpse {
namespace {

DiffusionModel DefaultModel() {
  DiffusionModel m;
  m.unet.cond_dim = m.observation.cond_dim();
  m.normalizer = ActionNormalizer({-2, -2, -0.2}, {2, 2, 0.2});
  torch::manual_seed(1);
  UnetModule net(m.unet);
  m.weights = ExportWeights(*net);
  return m;
}

const DiffusionModel& Model() {
  static const DiffusionModel model = DefaultModel();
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

void BM_Decision(benchmark::State& state, const std::string& sampler) {
  torch::set_num_threads(1);
  DiffusionPolicy policy(Model(), sampler);
  const std::vector<ObservationFrame> history = History();
  std::vector<float> normals(policy.NormalsPerDecision()), actions(policy.ActionsSize());
  std::mt19937 rng(1);
  std::normal_distribution<float> normal;
  for (float& z : normals) z = normal(rng);
  for (auto _ : state) {
    policy.Plan(history, normals, actions);
    benchmark::DoNotOptimize(actions.data());
  }
  state.counters["passes"] = static_cast<double>(policy.plan().size());
}
BENCHMARK_CAPTURE(BM_Decision, hybrid, std::string("hybrid"))->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Decision, ddim10, std::string("ddim-10"))->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Decision, ddpm100, std::string("ddpm"))->Unit(benchmark::kMillisecond);

void BM_ForwardPass(benchmark::State& state) {
  UnetForward net(Model().unet, Model().weights);
  std::vector<float> cond(Model().unet.cond_dim, 0.1f), x(48, 0.2f), eps(48);
  net.SetCondition(cond);
  for (auto _ : state) {
    net.PredictNoise(50, x, eps);
    benchmark::DoNotOptimize(eps.data());
  }
}
BENCHMARK(BM_ForwardPass)->Unit(benchmark::kMicrosecond);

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

void BM_TrainingStep(benchmark::State& state) {
  torch::set_num_threads(static_cast<int>(state.range(0)));
  UnetModule net(Model().unet);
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
BENCHMARK(BM_TrainingStep)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace
}  // namespace glimpse

BENCHMARK_MAIN();
