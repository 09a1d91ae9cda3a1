#include "estimators/diffusion_policy_trainer.h"

#include <ATen/CPUGeneratorImpl.h>
#include <torch/torch.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <numbers>
#include <stdexcept>
#include <thread>

#include "inference/random_stream.h"
#include "models/atomic_output.h"
#include "models/error_text.h"
#include "models/diffusion/noise_schedule.h"
#include "models/diffusion/torch/blas_threads.h"
#include "models/diffusion/torch/heap_reuse.h"
#include "models/diffusion/torch/unet_module.h"

namespace glimpse {
namespace {


constexpr uint64_t kValidationStream = 0x76616c6964ull;  // "valid"

std::string OptionsFingerprint(const DiffusionPolicyTrainer::Options& o, int cond_dim,
                               size_t samples) {
  std::string s = "steps=" + std::to_string(o.steps) + " batch=" + std::to_string(o.batch_size) +
                  " lr=" + std::to_string(o.learning_rate) + " warmup=" +
                  std::to_string(o.warmup_steps) + " seed=" + std::to_string(o.seed) +
                  " cond=" + std::to_string(cond_dim) + " samples=" + std::to_string(samples) +
                  " horizon=" + std::to_string(o.unet.horizon) + " dims=";
  for (int d : o.unet.down_dims) s += std::to_string(d) + ",";
  s += " kernel=" + std::to_string(o.unet.kernel_size);
  // Only for cross-attention, so a FiLM checkpoint made before it existed resumes.
  if (o.unet.conditioning == UnetConditioning::kCrossAttention)
    s += " cross_attention heads=" + std::to_string(o.unet.attention_heads) + " tokens=" +
         std::to_string(o.unet.cond_tokens) + " token_dim=" + std::to_string(o.unet.token_dim);
  return s;
}

// The thread counts LibTorch and OpenBLAS will run with: their sums, so the run's bits,
// depend on them.
int ResolvedThreads(const DiffusionPolicyTrainer::Options& o) {
  return o.threads > 0 ? o.threads : static_cast<int>(std::thread::hardware_concurrency());
}

// What else changes a run's result, to the last bit: the fingerprint above keeps its
// old form (rounded learning rate, no threads), so checkpoints made before this record
// existed still resume; where both sides have it, this is compared too.
std::string ExactOptions(const DiffusionPolicyTrainer::Options& o) {
  char lr[40], wd[40], ema[40];
  std::snprintf(lr, sizeof lr, "%.17g", o.learning_rate);
  std::snprintf(wd, sizeof wd, "%.17g", o.weight_decay);
  std::snprintf(ema, sizeof ema, "%.17g", o.ema_max_decay);
  return std::string("lr=") + lr + " weight_decay=" + wd + " ema_max_decay=" + ema +
         " groups=" + std::to_string(o.unet.groups) +
         " diffusion_steps=" + std::to_string(o.policy.diffusion_steps) +
         " threads=" + std::to_string(ResolvedThreads(o)) +
         " blas_threads=" + std::to_string(o.blas_threads);
}

// The fingerprint without the training set's size, the one field that needs the data.
std::string WithoutSamples(const std::string& fingerprint) {
  const size_t begin = fingerprint.find(" samples=");
  if (begin == std::string::npos) return fingerprint;
  const size_t end = fingerprint.find(' ', begin + 1);
  return fingerprint.substr(0, begin) + (end == std::string::npos ? "" : fingerprint.substr(end));
}

// Opens the checkpoint to resume, refusing one made with other options (compared
// without the training set's size unless `compare_samples`), kernels, demonstrations
// or data. Every failure, here or in `read` (which reads the rest), names the file.
void ReadCheckpoint(const DiffusionPolicyTrainer::Options& o, const std::string& fingerprint,
                    bool compare_samples,
                    const std::function<void(torch::serialize::InputArchive&)>& read) {
  if (!std::filesystem::exists(o.checkpoint_path))
    throw std::runtime_error(o.checkpoint_path + ": no checkpoint to resume from");
  try {
    torch::serialize::InputArchive archive;
    archive.load_from(o.checkpoint_path);
    c10::IValue value;
    archive.read("fingerprint", value);
    const std::string made =
        compare_samples ? value.toStringRef() : WithoutSamples(value.toStringRef());
    const std::string now = compare_samples ? fingerprint : WithoutSamples(fingerprint);
    if (made != now)
      throw std::runtime_error("made with other options (" + made + "; now " + now + ")");
    // Compared only where both sides have them: a checkpoint made before they were
    // kept resumes under any.
    struct Record {
      const char* key;
      const std::string& now;
      const char* advice;
    };
    const std::string exact = ExactOptions(o);
    for (const Record& r :
         {Record{"exact_options", exact,
                 "resume with its --threads, --blas-threads and --learning-rate"},
          Record{"kernels", o.kernels, "resume with its --kernels (and OPENBLAS_CORETYPE)"},
          Record{"demonstrations", o.demonstrations, "resume with the flags it was made with"},
          Record{"data", o.data, "resume with the data it was made from"}})
      if (!r.now.empty() && archive.try_read(r.key, value) && value.toStringRef() != r.now)
        throw std::runtime_error("made with the " + std::string(r.key) + " " +
                                 value.toStringRef() + ", now " + r.now +
                                 ", which would not continue it to the same result: " + r.advice);
    read(archive);
  } catch (const c10::Error& e) {
    throw std::runtime_error(o.checkpoint_path + ": cannot read the checkpoint: " +
                             e.what_without_backtrace());
  } catch (const std::runtime_error& e) {
    throw std::runtime_error(o.checkpoint_path + ": cannot resume: " + e.what());
  }
}

double LearningRate(const DiffusionPolicyTrainer::Options& o, int step) {
  if (step < o.warmup_steps) return o.learning_rate * (step + 1) / o.warmup_steps;
  const double progress =
      static_cast<double>(step - o.warmup_steps) / std::max(1, o.steps - o.warmup_steps);
  return o.learning_rate * 0.5 * (1.0 + std::cos(std::numbers::pi * progress));
}

struct Tensors {
  torch::Tensor actions;     // [N, H, 3] normalised
  torch::Tensor conditions;  // [N, cond]
};

Tensors ToTensors(const Demonstrations& d, const ActionNormalizer& normalizer) {
  std::vector<float> actions = d.actions;
  normalizer.Normalize(actions);
  const int64_t n = static_cast<int64_t>(d.size());
  Tensors t;
  t.actions = torch::from_blob(actions.data(), {n, d.horizon, Demonstrations::kActionDim},
                               torch::kFloat32)
                  .clone();
  t.conditions =
      torch::from_blob(const_cast<float*>(d.conditions.data()), {n, d.cond_dim}, torch::kFloat32)
          .clone();
  return t;
}

// The loss of `net` on a batch: noisy actions at steps t, noise eps.
torch::Tensor Loss(UnetModule& net, const torch::Tensor& x0, const torch::Tensor& cond,
                   const torch::Tensor& t, const torch::Tensor& eps,
                   const torch::Tensor& sqrt_abar, const torch::Tensor& sqrt_one_minus) {
  const torch::Tensor a = sqrt_abar.index_select(0, t).view({-1, 1, 1});
  const torch::Tensor b = sqrt_one_minus.index_select(0, t).view({-1, 1, 1});
  return torch::mse_loss(net->forward(a * x0 + b * eps, t, cond), eps);
}

void CopyParameters(torch::nn::Module& from, torch::nn::Module& to) {
  torch::NoGradGuard no_grad;
  auto src = from.parameters();
  auto dst = to.parameters();
  for (size_t i = 0; i < src.size(); ++i) dst[i].copy_(src[i]);
}

}  // namespace

bool DiffusionPolicyTrainer::Options::IsValid(std::string* why) const {
  auto fail = [&](const std::string& message) {
    if (why) *why = message;
    return false;
  };
  if (steps < 1) return fail("steps = " + std::to_string(steps) + "; must be >= 1");
  // Above 2^16 samples a batch the step's buffers alone take gigabytes.
  if (batch_size < 1 || batch_size > 65536)
    return fail("batch_size = " + std::to_string(batch_size) + "; must be in [1, 65536]");
  // AdamW's steps are about the learning rate in size: above 1 the weights diverge.
  if (!(learning_rate > 0.0 && learning_rate <= 1.0))
    return fail("learning_rate = " + ShownNumber(learning_rate) + "; must be in (0, 1]");
  if (warmup_steps < 1) return fail("warmup_steps = " + std::to_string(warmup_steps) + "; must be >= 1");
  if (!(weight_decay >= 0.0)) return fail("weight_decay must be >= 0");
  if (!(ema_max_decay >= 0.0 && ema_max_decay < 1.0)) return fail("ema_max_decay must be in [0, 1)");
  if (validation_every < 1) return fail("validation_every must be >= 1");
  if (validation_samples < 1) return fail("validation_samples must be >= 1");
  if (threads < 0) return fail("threads = " + std::to_string(threads) + "; must be >= 0 (0: every core)");
  if (blas_threads < 0) return fail("blas_threads = " + std::to_string(blas_threads) + "; must be >= 0");
  if (resume && checkpoint_path.empty()) return fail("resume needs a checkpoint path");
  return observation.IsValid(why);
}

DiffusionPolicyTrainer::DiffusionPolicyTrainer(Options options) : options_(std::move(options)) {
  std::string why;
  if (!options_.IsValid(&why)) throw std::invalid_argument("trainer options: " + why);
}

bool IsCheckpointFile(const std::string& path) {
  // Every zip file starts so; only the trainer's archives hold a fingerprint.
  if (!FileStartsWith(path, std::string_view("PK\x03\x04", 4))) return false;
  try {
    torch::serialize::InputArchive archive;
    archive.load_from(path);
    c10::IValue fingerprint;
    return archive.try_read("fingerprint", fingerprint) && fingerprint.isString();
  } catch (const std::exception&) {
    return false;
  }
}

void DiffusionPolicyTrainer::CheckResumable(const Options& o) {
  if (!o.resume) return;
  std::string why;
  if (!o.IsValid(&why)) throw std::invalid_argument("trainer options: " + why);
  ReadCheckpoint(o, OptionsFingerprint(o, o.observation.cond_dim(), 0),
                 /*compare_samples=*/false, [](torch::serialize::InputArchive&) {});
}

DiffusionModel DiffusionPolicyTrainer::Train(const Demonstrations& training,
                                             const Demonstrations& validation,
                                             Summary* summary) const {
  const Options& o = options_;
  const auto started = std::chrono::steady_clock::now();
  if (training.size() == 0) throw std::invalid_argument("no training demonstrations");
  if (training.cond_dim != o.observation.cond_dim())
    throw std::invalid_argument("demonstrations have cond_dim " +
                                std::to_string(training.cond_dim) + "; the encoder gives " +
                                std::to_string(o.observation.cond_dim()));
  if (training.horizon != o.unet.horizon)
    throw std::invalid_argument("demonstrations have horizon " + std::to_string(training.horizon) +
                                "; the network has " + std::to_string(o.unet.horizon));
  // Its folder now, not at the first checkpoint, a validation interval of work later.
  if (!o.checkpoint_path.empty())
    // Resuming, ReadCheckpoint below refuses anything but a checkpoint before a byte is
    // written: the 74 MB archive is read once for that, not twice.
    CheckFileOutput(o.checkpoint_path, /*overwrite=*/true,
                    o.resume ? MayReplace([](const std::string&) { return true; })
                             : MayReplace(IsCheckpointFile));
  torch::set_num_threads(ResolvedThreads(o));
  if (o.keep_freed_memory) KeepFreedMemoryForReuse();  // speed only: no bits change
  if (o.blas_threads > 0) SetOpenBlasThreads(o.blas_threads);
  UnetConfig config = o.unet;
  config.cond_dim = training.cond_dim;
  // One memory token per observation frame unless the caller chose another split.
  if (config.conditioning == UnetConditioning::kCrossAttention && config.cond_tokens == 0 &&
      config.cond_dim > 0)
    config.cond_tokens = o.observation.observation_steps;

  const ActionNormalizer normalizer = ActionNormalizer::Fit(training.actions, 3);
  const Tensors train = ToTensors(training, normalizer);
  const Demonstrations& val_source = validation.size() > 0 ? validation : training;
  const Tensors val = ToTensors(val_source, normalizer);

  const NoiseSchedule schedule(o.policy.diffusion_steps);
  std::vector<float> sa, sb;
  for (int t = 0; t < schedule.num_steps(); ++t) {
    sa.push_back(static_cast<float>(std::sqrt(schedule.alpha_bar(t))));
    sb.push_back(static_cast<float>(std::sqrt(1.0 - schedule.alpha_bar(t))));
  }
  const torch::Tensor sqrt_abar = torch::tensor(sa), sqrt_one_minus = torch::tensor(sb);

  // Fixed validation draws: the same samples, steps and noise at every validation.
  at::Generator vgen =
      at::detail::createCPUGenerator(RandomStream::Mix(o.seed ^ kValidationStream));
  const int64_t nv = std::min<int64_t>(o.validation_samples, val.actions.size(0));
  const torch::Tensor v_idx = torch::randperm(val.actions.size(0), vgen, torch::kLong).slice(0, 0, nv);
  const torch::Tensor v_x0 = val.actions.index_select(0, v_idx);
  const torch::Tensor v_cond = val.conditions.index_select(0, v_idx);
  const torch::Tensor v_t = torch::randint(schedule.num_steps(), {nv}, vgen, torch::kLong);
  const torch::Tensor v_eps = torch::randn(v_x0.sizes(), vgen);

  torch::manual_seed(o.seed);  // initial weights
  UnetModule net(config), ema(config);
  CopyParameters(*net, *ema);
  torch::optim::AdamW optimizer(
      net->parameters(),
      torch::optim::AdamWOptions(o.learning_rate).weight_decay(o.weight_decay));

  auto validate = [&]() {
    torch::NoGradGuard no_grad;
    ema->eval();
    double total = 0.0;
    for (int64_t b = 0; b < nv; b += 512) {
      const int64_t e = std::min<int64_t>(nv, b + 512);
      total += Loss(ema, v_x0.slice(0, b, e), v_cond.slice(0, b, e), v_t.slice(0, b, e),
                    v_eps.slice(0, b, e), sqrt_abar, sqrt_one_minus)
                   .item<double>() *
               static_cast<double>(e - b);
    }
    return total / static_cast<double>(nv);
  };

  const std::string fingerprint = OptionsFingerprint(o, config.cond_dim, training.size());
  int start = 0;
  double window_loss = 0.0;
  int window_count = 0;
  Summary s;
  if (!o.resume) s.initial_validation_loss = validate();  // a resumed run reads it back
  if (o.resume) {
    ReadCheckpoint(o, fingerprint, /*compare_samples=*/true,
                   [&](torch::serialize::InputArchive& archive) {
                     torch::serialize::InputArchive model_archive, ema_archive, optimizer_archive;
                     archive.read("model", model_archive);
                     archive.read("ema", ema_archive);
                     archive.read("optimizer", optimizer_archive);
                     net->load(model_archive);
                     ema->load(ema_archive);
                     optimizer.load(optimizer_archive);
                     c10::IValue value;
                     archive.read("step", value);
                     start = static_cast<int>(value.toInt());
                     archive.read("initial_validation_loss", value);
                     s.initial_validation_loss = value.toDouble();
                   });
    s.resumed_from = start;
  }

  auto checkpoint = [&](int step) {
    if (o.checkpoint_path.empty()) return;
    torch::serialize::OutputArchive archive, model_archive, ema_archive, optimizer_archive;
    net->save(model_archive);
    ema->save(ema_archive);
    optimizer.save(optimizer_archive);
    archive.write("fingerprint", c10::IValue(fingerprint));
    archive.write("exact_options", c10::IValue(ExactOptions(o)));
    if (!o.kernels.empty()) archive.write("kernels", c10::IValue(o.kernels));
    if (!o.demonstrations.empty())
      archive.write("demonstrations", c10::IValue(o.demonstrations));
    if (!o.data.empty()) archive.write("data", c10::IValue(o.data));
    archive.write("step", c10::IValue(static_cast<int64_t>(step)));
    archive.write("initial_validation_loss", c10::IValue(s.initial_validation_loss));
    archive.write("model", model_archive);
    archive.write("ema", ema_archive);
    archive.write("optimizer", optimizer_archive);
    // Written beside, then renamed: an interruption leaves the previous checkpoint.
    const std::string tmp = o.checkpoint_path + ".tmp";
    try {
      archive.save_to(tmp);
    } catch (const c10::Error& e) {
      throw std::runtime_error(o.checkpoint_path + ": cannot write the checkpoint: " +
                               e.what_without_backtrace());
    }
    std::error_code ec;
    std::filesystem::rename(tmp, o.checkpoint_path, ec);
    if (ec)
      throw std::runtime_error(o.checkpoint_path + ": cannot write the checkpoint: " +
                               ec.message());
  };

  net->train();
  double validation_loss = NAN;
  for (int step = start; step < o.steps; ++step) {
    for (auto& group : optimizer.param_groups())
      static_cast<torch::optim::AdamWOptions&>(group.options()).lr(LearningRate(o, step));
    // The batch of step k comes from a generator seeded by (seed, k) alone.
    at::Generator gen =
        at::detail::createCPUGenerator(RandomStream::Mix(o.seed ^ RandomStream::Mix(step + 1)));
    const torch::Tensor idx = torch::randint(train.actions.size(0), {o.batch_size}, gen, torch::kLong);
    const torch::Tensor t = torch::randint(schedule.num_steps(), {o.batch_size}, gen, torch::kLong);
    const torch::Tensor x0 = train.actions.index_select(0, idx);
    const torch::Tensor eps = torch::randn(x0.sizes(), gen);
    optimizer.zero_grad();
    const torch::Tensor loss =
        Loss(net, x0, train.conditions.index_select(0, idx), t, eps, sqrt_abar, sqrt_one_minus);
    loss.backward();
    optimizer.step();
    {
      torch::NoGradGuard no_grad;
      const double decay = std::clamp(1.0 - std::pow(1.0 + step, -0.75), 0.0, o.ema_max_decay);
      auto src = net->parameters();
      auto dst = ema->parameters();
      for (size_t i = 0; i < src.size(); ++i) dst[i].mul_(decay).add_(src[i], 1.0 - decay);
    }
    // A diverged run is an error, before its weights reach a checkpoint or a model.
    if (!std::isfinite(loss.item<double>()))
      throw std::runtime_error("training diverged at step " + std::to_string(step + 1) +
                               ": the loss is not finite; the last checkpoint is kept "
                               "(lower the learning rate)");
    window_loss += loss.item<double>();
    ++window_count;
    const bool boundary = (step + 1) % o.validation_every == 0 || step + 1 == o.steps;
    if (boundary) {
      validation_loss = validate();
      net->train();
      s.training_loss = window_loss / window_count;
      window_loss = 0.0;
      window_count = 0;
      checkpoint(step + 1);
    }
    if (o.progress) {
      const double elapsed =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
      o.progress(step + 1, o.steps, loss.item<double>(), boundary ? validation_loss : NAN,
                 elapsed);
    }
  }
  if (start >= o.steps) validation_loss = validate();

  s.steps_done = o.steps;
  s.validation_loss = validation_loss;
  s.training_samples = training.size();
  s.validation_samples = static_cast<size_t>(nv);
  s.wall_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  if (summary) *summary = s;

  DiffusionModel model;
  model.unet = config;
  model.observation = o.observation;
  model.normalizer = normalizer;
  model.policy = o.policy;
  model.training_json = o.training_json;
  model.weights = ExportWeights(*ema);
  return model;
}

}  // namespace glimpse
