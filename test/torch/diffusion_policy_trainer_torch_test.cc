// Tests for estimators/diffusion_policy_trainer.h on a tiny network: the loss falls, the
// trained policy reproduces the demonstrated actions, and a stopped run resumed from
// its checkpoint ends where an uninterrupted one does.
#include "estimators/diffusion_policy_trainer.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "models/diffusion/noise_schedule.h"
#include "models/diffusion/torch/blas_threads.h"
#include "models/diffusion/unet_forward.h"
#include "test/inference/small_paper_dataset.h"
#include "test/scratch_directory.h"

#include <random>

namespace glimpse {
namespace {

namespace fs = std::filesystem;

// Validation loss after 300 steps of the tiny cross-attention network against its
// initial value: measured at 0.105 (recorded as validation_loss_ratio); the bound
// leaves room for other machines' rounding.
constexpr double kCrossAttentionLossRatio = 0.3;

struct TinyProblem {
  Demonstrations training, validation;
  DemonstrationOptions demo;
};

const TinyProblem& Problem() {
  static const TinyProblem* problem = [] {
    auto* p = new TinyProblem;
    const Dataset d = testing::SimulateSmallPaperDataset({.r_obs = 70.0, .theta_obs = 0.5236,
                                                          .p_obs = 1.0, .trajectories = 6,
                                                          .max_steps = 400, .seed = 21});
    p->demo.observation.max_obstacles = 2;
    p->demo.horizon = 8;
    p->demo.action_stride = 4;
    p->demo.frame_step = 2;
    const std::vector<uint32_t> train = {0, 1, 2, 3, 4}, val = {5};
    p->training = BuildDemonstrations(d, PaperAgentModel(), p->demo, train);
    p->validation = BuildDemonstrations(d, PaperAgentModel(), p->demo, val);
    return p;
  }();
  return *problem;
}

DiffusionPolicyTrainer::Options TinyOptions(int steps) {
  DiffusionPolicyTrainer::Options o;
  o.unet.horizon = 8;
  o.unet.down_dims = {16, 32};
  o.unet.groups = 4;
  o.unet.kernel_size = 3;
  o.unet.step_embed_dim = 16;
  o.observation = Problem().demo.observation;
  o.unet.cond_dim = o.observation.cond_dim();
  o.policy.action_stride = 4;
  o.policy.executed_actions = 4;
  o.steps = steps;
  o.batch_size = 64;
  o.learning_rate = 2e-3;
  o.warmup_steps = 20;
  o.validation_every = 50;
  o.validation_samples = 256;
  o.threads = 1;
  o.seed = 5;
  return o;
}

TEST(DiffusionPolicyTrainerTest, LossFallsAndThePolicyReproducesDemonstratedActions) {
  const TinyProblem& p = Problem();
  DiffusionPolicyTrainer::Summary summary;
  const DiffusionModel model =
      DiffusionPolicyTrainer(TinyOptions(1500)).Train(p.training, p.validation, &summary);
  EXPECT_EQ(summary.steps_done, 1500);
  EXPECT_LT(summary.validation_loss, 0.35 * summary.initial_validation_loss);

  // Deterministic DDIM from training observations reproduces the displacements far
  // better than the best observation-blind policy does.
  // The network is conditioned on the recorded encodings directly.
  const int a = model.unet.horizon * 3;
  std::vector<float> normals(a), actions(a);
  std::mt19937 rng(3);
  std::normal_distribution<float> normal;
  double error = 0.0, baseline = 0.0;
  int count = 0;
  // The trivial policy: the mean displacement, whatever was observed.
  double mean_dx = 0.0, mean_dy = 0.0;
  for (size_t i = 0; i < p.training.actions.size(); i += 3) {
    mean_dx += p.training.actions[i] / (p.training.actions.size() / 3);
    mean_dy += p.training.actions[i + 1] / (p.training.actions.size() / 3);
  }
  UnetForward net(model.unet, model.weights);
  for (size_t s = 0; s < p.training.size(); s += 37) {
    for (float& z : normals) z = normal(rng);
    net.SetCondition({p.training.conditions.data() + s * p.training.cond_dim,
                      static_cast<size_t>(p.training.cond_dim)});
    NoiseSchedule schedule(100);
    std::copy(normals.begin(), normals.begin() + a, actions.begin());
    std::vector<float> eps(a);
    for (const SamplerStep& step : DdimPlan(schedule, 10)) {
      net.PredictNoise(step.t, actions, eps);
      schedule.Apply(step, eps, actions, normals);
    }
    model.normalizer.Unnormalize(actions);
    for (int k = 0; k < 4; ++k) {  // the executed part
      const float* truth = p.training.actions.data() + s * a + 3 * k;
      error += std::hypot(actions[3 * k] - truth[0], actions[3 * k + 1] - truth[1]);
      baseline += std::hypot(mean_dx - truth[0], mean_dy - truth[1]);
      ++count;
    }
  }
  ASSERT_GT(count, 20);
  // The conditional is learned: a third of the trivial policy's error at most.
  EXPECT_LT(error, baseline / 3.0) << "learned " << error / count << ", trivial "
                                   << baseline / count << " per action";
}

TEST(DiffusionPolicyTrainerTest, CrossAttentionLossFallsAndTheModelRunsWithoutLibTorch) {
  const TinyProblem& p = Problem();
  DiffusionPolicyTrainer::Options o = TinyOptions(300);
  o.unet.conditioning = UnetConditioning::kCrossAttention;
  o.unet.attention_heads = 2;
  o.unet.token_dim = 16;
  DiffusionPolicyTrainer::Summary summary;
  const DiffusionModel model = DiffusionPolicyTrainer(o).Train(p.training, p.validation, &summary);
  RecordProperty("validation_loss_ratio",
                 std::to_string(summary.validation_loss / summary.initial_validation_loss));
  EXPECT_LT(summary.validation_loss, kCrossAttentionLossRatio * summary.initial_validation_loss);
  // One memory token per observation frame, as the trainer resolves cond_tokens = 0.
  EXPECT_EQ(model.unet.conditioning, UnetConditioning::kCrossAttention);
  EXPECT_EQ(model.unet.cond_tokens, p.demo.observation.observation_steps);
  EXPECT_EQ(model.weights.count("mid.0.film.weight"), 0u);
  EXPECT_EQ(model.weights.count("tokens.position"), 1u);
  std::string why;
  EXPECT_TRUE(model.IsValid(&why)) << why;
  // The Eigen forward pass takes the trained weights and gives finite noise.
  UnetForward net(model.unet, model.weights);
  net.SetCondition({p.training.conditions.data(), static_cast<size_t>(p.training.cond_dim)});
  std::vector<float> x(model.unet.horizon * 3, 0.5f), eps(x.size());
  net.PredictNoise(50, x, eps);
  for (float v : eps) EXPECT_TRUE(std::isfinite(v));
}

TEST(DiffusionPolicyTrainerTest, ResumedRunEndsBitIdenticalToAnUninterruptedOne) {
  const TinyProblem& p = Problem();
  const testing::ScratchDirectory scratch("glimpse_resume");  // removed even on a failure
  const fs::path& dir = scratch.path();
  DiffusionPolicyTrainer::Options o = TinyOptions(60);
  o.validation_every = 20;
  o.kernels = R"({"aten":"avx2","onednn":"avx2"})";
  o.demonstrations = R"({"frame":"world"})";
  o.data = R"({"meta.json":{"bytes":9,"crc32":"cbf43926"}})";
  const DiffusionModel straight = DiffusionPolicyTrainer(o).Train(p.training, p.validation, nullptr);

  o.checkpoint_path = (dir / "run.ckpt").string();
  DiffusionPolicyTrainer::Options stopping = o;
  stopping.progress = [](int step, int, double, double, double) {
    if (step == 40) throw std::runtime_error("interrupted");  // after the step-40 checkpoint
  };
  EXPECT_THROW(DiffusionPolicyTrainer(stopping).Train(p.training, p.validation, nullptr),
               std::runtime_error);
  ASSERT_TRUE(fs::exists(o.checkpoint_path));
  o.resume = true;
  DiffusionPolicyTrainer::Summary summary;
  const DiffusionModel resumed = DiffusionPolicyTrainer(o).Train(p.training, p.validation, &summary);
  EXPECT_EQ(summary.resumed_from, 40);
  for (const auto& [name, t] : straight.weights)
    EXPECT_EQ(resumed.weights.at(name).values, t.values) << name;

  // What a new run may replace at the checkpoint path: the trainer's own archive, not
  // any zip file (a user's backup.zip starts with the same four bytes).
  EXPECT_TRUE(IsCheckpointFile(o.checkpoint_path));
  std::ofstream(dir / "backup.zip", std::ios::binary) << std::string("PK\x03\x04", 4) << "junk";
  EXPECT_FALSE(IsCheckpointFile((dir / "backup.zip").string()));
  EXPECT_FALSE(IsCheckpointFile((dir / "none.zip").string()));

  // A checkpoint made with other options is refused, naming the file.
  DiffusionPolicyTrainer::Options other = o;
  other.steps = 80;
  try {
    DiffusionPolicyTrainer(other).Train(p.training, p.validation, nullptr);
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_THAT(e.what(), ::testing::HasSubstr("run.ckpt"));
  }
  // So is one made with other kernels (they give other bits), naming both; without
  // kernels to compare (a checkpoint from before they were kept) it resumes.
  DiffusionPolicyTrainer::Options wider = o;
  wider.kernels = R"({"aten":"avx2","onednn":"avx512_core_bf16"})";
  try {
    DiffusionPolicyTrainer(wider).Train(p.training, p.validation, nullptr);
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_THAT(e.what(), ::testing::HasSubstr("run.ckpt: cannot resume: made with the kernels "
                                               "{\"aten\":\"avx2\",\"onednn\":\"avx2\"}, now "
                                               "{\"aten\":\"avx2\",\"onednn\":\"avx512_core_bf16\"}"));
  }
  // CheckResumable says the same before any demonstrations exist: it passes the
  // checkpoint these options made (the training set's size is the one thing it cannot
  // compare) and refuses other options, other kernels and a missing file, naming it.
  EXPECT_NO_THROW(DiffusionPolicyTrainer::CheckResumable(o));
  auto refusal = [](const DiffusionPolicyTrainer::Options& options) {
    try {
      DiffusionPolicyTrainer::CheckResumable(options);
    } catch (const std::runtime_error& e) {
      return std::string(e.what());
    }
    return std::string("not refused");
  };
  EXPECT_THAT(refusal(other), ::testing::HasSubstr("run.ckpt: cannot resume: made with other "
                                                   "options"));
  DiffusionPolicyTrainer::Options other_cone = o;
  other_cone.observation.max_obstacles += 1;  // another cond_dim: another network
  EXPECT_THAT(refusal(other_cone), ::testing::HasSubstr("run.ckpt: cannot resume: made with "
                                                        "other options"));
  EXPECT_THAT(refusal(wider), ::testing::HasSubstr("run.ckpt: cannot resume: made with the "
                                                   "kernels "));
  // Another thread count sums in another order, and a learning rate 1e-7 away printed
  // the same at six decimals: both gave a run that was neither, silently.
  DiffusionPolicyTrainer::Options more_threads = o;
  more_threads.threads = o.threads + 1;
  EXPECT_THAT(refusal(more_threads),
              ::testing::HasSubstr("run.ckpt: cannot resume: made with the exact_options"));
  EXPECT_THAT(refusal(more_threads), ::testing::HasSubstr("resume with its --threads"));
  DiffusionPolicyTrainer::Options nearby_rate = o;
  nearby_rate.learning_rate = o.learning_rate + 1e-7;
  EXPECT_THAT(refusal(nearby_rate),
              ::testing::HasSubstr("run.ckpt: cannot resume: made with the exact_options"));
  DiffusionPolicyTrainer::Options missing = o;
  missing.checkpoint_path = (dir / "none.ckpt").string();
  EXPECT_THAT(refusal(missing), ::testing::HasSubstr("none.ckpt: no checkpoint to resume from"));
  DiffusionPolicyTrainer::Options fresh = o;
  fresh.resume = false;
  fresh.checkpoint_path = missing.checkpoint_path;
  EXPECT_NO_THROW(DiffusionPolicyTrainer::CheckResumable(fresh));  // nothing to resume
  {
    std::ofstream(dir / "corrupt.ckpt") << "not an archive";
    missing.checkpoint_path = (dir / "corrupt.ckpt").string();
    EXPECT_THAT(refusal(missing), ::testing::HasSubstr("corrupt.ckpt: cannot read the checkpoint"));
  }

  // Demonstrations made another way are refused like other kernels, naming both.
  DiffusionPolicyTrainer::Options relabelled = o;
  relabelled.demonstrations = R"({"frame":"agent"})";
  const std::string demonstrations_refused =
      "run.ckpt: cannot resume: made with the demonstrations {\"frame\":\"world\"}, now "
      "{\"frame\":\"agent\"}";
  auto training_refusal = [&p](const DiffusionPolicyTrainer::Options& options) {
    try {
      DiffusionPolicyTrainer(options).Train(p.training, p.validation, nullptr);
    } catch (const std::runtime_error& e) {
      return std::string(e.what());
    }
    return std::string("not refused");
  };
  EXPECT_THAT(refusal(relabelled), ::testing::HasSubstr(demonstrations_refused));
  EXPECT_THAT(training_refusal(relabelled), ::testing::HasSubstr(demonstrations_refused));

  // So is other data (of the same size: these are the same demonstrations).
  DiffusionPolicyTrainer::Options elsewhere = o;
  elsewhere.data = R"({"meta.json":{"bytes":9,"crc32":"e8b7be43"}})";
  const std::string data_refused =
      "run.ckpt: cannot resume: made with the data {\"meta.json\":{\"bytes\":9,\"crc32\":"
      "\"cbf43926\"}}, now {\"meta.json\":{\"bytes\":9,\"crc32\":\"e8b7be43\"}}";
  EXPECT_THAT(refusal(elsewhere), ::testing::HasSubstr(data_refused));
  EXPECT_THAT(training_refusal(elsewhere), ::testing::HasSubstr(data_refused));

  DiffusionPolicyTrainer::Options unrecorded = o;
  unrecorded.resume = false;
  unrecorded.kernels.clear();
  unrecorded.demonstrations.clear();
  unrecorded.data.clear();
  DiffusionPolicyTrainer(unrecorded).Train(p.training, p.validation, nullptr);
  wider.resume = true;
  EXPECT_NO_THROW(DiffusionPolicyTrainer(wider).Train(p.training, p.validation, nullptr));
  relabelled.resume = true;
  EXPECT_NO_THROW(DiffusionPolicyTrainer(relabelled).Train(p.training, p.validation, nullptr));
  elsewhere.resume = true;
  EXPECT_NO_THROW(DiffusionPolicyTrainer(elsewhere).Train(p.training, p.validation, nullptr));
}

// Training sets OpenBLAS's pool to Options::blas_threads, and 0 leaves it alone.
TEST(DiffusionPolicyTrainerTest, SetsTheBlasThreadsItIsGiven) {
  const int original = OpenBlasThreads();
  if (original == 0) GTEST_SKIP() << "libblas.so.3 is not OpenBLAS (scripts/setup.sh sets it)";
  const TinyProblem& p = Problem();
  DiffusionPolicyTrainer::Options o = TinyOptions(1);
  ASSERT_EQ(SetOpenBlasThreads(2), 2);
  DiffusionPolicyTrainer(o).Train(p.training, p.validation, nullptr);
  EXPECT_EQ(OpenBlasThreads(), 1);
  o.blas_threads = 0;
  ASSERT_EQ(SetOpenBlasThreads(2), 2);
  DiffusionPolicyTrainer(o).Train(p.training, p.validation, nullptr);
  EXPECT_EQ(OpenBlasThreads(), 2);
  SetOpenBlasThreads(original);
}

TEST(DiffusionPolicyTrainerTest, RefusesEmptyAndMismatchedDemonstrations) {
  EXPECT_THROW(DiffusionPolicyTrainer(TinyOptions(5)).Train({}, {}, nullptr), std::invalid_argument);
  DiffusionPolicyTrainer::Options o = TinyOptions(5);
  o.observation.max_obstacles = 3;  // another observation size than the demonstrations
  EXPECT_THROW(DiffusionPolicyTrainer(o).Train(Problem().training, {}, nullptr),
               std::invalid_argument);
  o = TinyOptions(0);
  EXPECT_THROW(DiffusionPolicyTrainer{o}, std::invalid_argument);
  o = TinyOptions(5);
  o.blas_threads = -1;
  EXPECT_THROW(DiffusionPolicyTrainer{o}, std::invalid_argument);
}

}  // namespace
}  // namespace glimpse
