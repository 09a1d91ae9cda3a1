// glimpse train-policy: behaviour cloning of a diffusion policy on a dataset folder
// (estimators/diffusion_policy_trainer.h), written as one model file.
#include <charconv>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>
#include <system_error>

#include "estimators/diffusion_policy_trainer.h"
#include "examples/cli/cli_common.h"
#include "models/atomic_output.h"
#include "models/diffusion/diffusion_model_file.h"
#include "models/error_text.h"
#include "models/dataset_io.h"
#include "models/diffusion/torch/training_kernels.h"

namespace glimpse::cli {

void AddTrainPolicyCommand(CLI::App& app) {
  struct Args {
    std::string data, out, checkpoint, down_dims = "64,128,256", conditioning = "film";
    std::string frame = "world", kernels = "avx2";
    int steps = 4000, batch_size = 256, threads = 0, stride = 4, horizon = 16, kernel = 5;
    int attention_heads = UnetConfig{}.attention_heads, token_dim = UnetConfig{}.token_dim;
    int max_obstacles = 5, executed = 8, frame_step = 1, validation_every = 250;
    int blas_threads = DiffusionPolicyTrainer::Options{}.blas_threads;
    double learning_rate = 5e-4, validation_fraction = 0.05;
    uint64_t seed = 1;
    bool resume = false, force = false, json = false, goal_reached_only = false;
    bool expert_labels = false;
  };
  auto args = std::make_shared<Args>();
  CLI::App* cmd = app.add_subcommand(
      "train-policy", "Train a diffusion policy on a dataset by behaviour cloning (LibTorch)");
  cmd->add_option("--data", args->data, "dataset folder (glimpse simulate)")->required();
  cmd->add_option("--out", args->out, "model file to write")->required();
  cmd->add_option("--steps", args->steps, "optimiser steps (default 4000)");
  cmd->add_option("--batch-size", args->batch_size, "samples per step (default 256)");
  cmd->add_option("--learning-rate", args->learning_rate, "peak AdamW learning rate (default 5e-4)");
  cmd->add_option("--seed", args->seed, "seed of weights, batches and split (default 1)")
      ->check(Unsigned());
  cmd->add_option("--threads", args->threads, "LibTorch threads (default: all)");
  cmd->add_option("--blas-threads", args->blas_threads,
                  "OpenBLAS threads for LibTorch's matrix products (default 1; 0 leaves "
                  "OpenBLAS's own pool, a thread a core, which competes with LibTorch's)");
  cmd->add_option("--kernels", args->kernels,
                  "avx2 (default) or native: avx2 caps LibTorch's kernels at AVX2, so an "
                  "AVX-512 machine trains the same model as an AVX2 one; native is faster there");
  cmd->add_option("--validation-fraction", args->validation_fraction,
                  "trajectories held out for validation (default 0.05)");
  cmd->add_option("--validation-every", args->validation_every,
                  "steps between validation and checkpoints (default 250)");
  cmd->add_option("--action-stride", args->stride, "simulation steps per action (default 4)");
  cmd->add_option("--horizon", args->horizon, "actions predicted per decision (default 16)");
  cmd->add_option("--executed-actions", args->executed, "actions executed per decision (default 8)");
  cmd->add_option("--down-dims", args->down_dims, "U-Net widths (default 64,128,256)");
  cmd->add_option("--kernel-size", args->kernel, "convolution kernel (default 5)");
  cmd->add_option("--conditioning", args->conditioning,
                  "film (default) or cross_attention: how the observations reach the U-Net");
  cmd->add_option("--attention-heads", args->attention_heads,
                  "cross_attention: heads; divides every --down-dims entry (default 4)");
  cmd->add_option("--token-dim", args->token_dim,
                  "cross_attention: width of the memory tokens (default 64)");
  cmd->add_option("--max-obstacles", args->max_obstacles,
                  "nearest detected obstacles encoded (default 5)");
  cmd->add_option("--frame", args->frame,
                  "world (default), agent or goal: the frame of observations and actions "
                  "(agent: origin at the agent, x along its sensor; goal: x towards the "
                  "goal)");
  cmd->add_option("--frame-step", args->frame_step, "use every k-th step as a sample (default 1)");
  cmd->add_flag("--goal-reached-only", args->goal_reached_only,
                "learn only from trajectories that reached the goal (after the split)");
  cmd->add_flag("--expert-labels", args->expert_labels,
                "label every sample with the noise-free reference policy's moves from its "
                "state (DART: for data simulated with --sigma-v/--sigma-omega)");
  cmd->add_option("--checkpoint", args->checkpoint, "checkpoint file (default OUT.ckpt)");
  cmd->add_flag("--resume", args->resume, "continue from the checkpoint");
  cmd->add_flag("--force", args->force, "replace an existing model file and checkpoint");
  cmd->add_flag("--json", args->json, "print the training summary as JSON");
  cmd->callback([args]() {
    const std::string checkpoint = args->checkpoint.empty() ? args->out + ".ckpt" : args->checkpoint;
    // Before any LibTorch operator: the cap cannot be applied once kernels are chosen.
    // First of all, so that no later step (the checkpoint check below reads an archive
    // through LibTorch) can come before it.
    const TrainingKernels cap = TrainingKernelsFromName(args->kernels, "train-policy: --kernels");
    UseTrainingKernels(cap);
    // Refuse before the work, not after it.
    RequireThreads(args->threads);
    if (std::filesystem::weakly_canonical(checkpoint) ==
        std::filesystem::weakly_canonical(args->out))
      throw std::invalid_argument("--checkpoint is --out (" + args->out +
                                  "): the checkpoint would take the model's place");
    CheckFileOutput(args->out, args->force, IsDiffusionModelFile);
    if (std::filesystem::exists(checkpoint) && !args->resume && !args->force)
      throw std::runtime_error(checkpoint +
                               ": a checkpoint exists; pass --resume to continue it or --force "
                               "to start again");
    // Its folder, not a folder itself, and a checkpoint if it exists; when resuming,
    // CheckResumable below reads it (and refuses anything else) once, not twice.
    CheckFileOutput(checkpoint, /*overwrite=*/true,
                    args->resume ? MayReplace([](const std::string&) { return true; })
                                 : MayReplace(IsCheckpointFile));
    DiffusionPolicyTrainer::Options o;
    o.steps = args->steps;
    o.batch_size = args->batch_size;
    o.learning_rate = args->learning_rate;
    o.seed = args->seed;
    o.threads = args->threads;
    o.blas_threads = args->blas_threads;
    o.validation_every = args->validation_every;
    o.observation.max_obstacles = args->max_obstacles;
    if (!ParsePolicyFrame(args->frame, &o.observation.frame))
      throw std::invalid_argument("train-policy: --frame '" + args->frame +
                                  "'; must be world, agent or goal");
    o.unet.horizon = args->horizon;
    o.unet.kernel_size = args->kernel;
    o.unet.down_dims.clear();
    for (const std::string& d : SplitList(args->down_dims)) {
      int width = 0;
      const auto [end, ec] = std::from_chars(d.data(), d.data() + d.size(), width);
      if (ec != std::errc() || end != d.data() + d.size())
        throw std::invalid_argument(
            "train-policy: --down-dims '" + args->down_dims + "': '" + d + "' is " +
            (ec == std::errc::result_out_of_range ? "out of range" : "not an integer"));
      o.unet.down_dims.push_back(width);
    }
    o.unet.cond_dim = o.observation.cond_dim();
    if (!ParseUnetConditioning(args->conditioning, &o.unet.conditioning))
      throw std::invalid_argument("train-policy: --conditioning '" + args->conditioning +
                                  "'; must be film or cross_attention");
    o.unet.attention_heads = args->attention_heads;
    o.unet.token_dim = args->token_dim;
    if (o.unet.conditioning == UnetConditioning::kCrossAttention)
      o.unet.cond_tokens = o.observation.observation_steps;  // one token a frame
    o.policy.action_stride = args->stride;
    o.policy.executed_actions = args->executed;
    o.checkpoint_path = checkpoint;
    o.resume = args->resume;
    // Every option is checked before the data load (tens of seconds for a large set).
    std::string why;
    if (!o.unet.IsValid(&why) || !o.IsValid(&why))
      throw std::invalid_argument("train-policy: " + why);
    if (args->executed < 1 || args->executed > args->horizon)
      throw std::invalid_argument("--executed-actions must be in [1, --horizon]");
    // The demonstrations' own options too, which would otherwise fail after the load.
    // A plan spans stride x horizon steps, counted in int: 2^29 overflowed and crashed.
    if (args->stride < 1 || args->stride > kMaxActionStride)
      throw std::invalid_argument("--action-stride = " + std::to_string(args->stride) +
                                  "; must be in [1, " + std::to_string(kMaxActionStride) + "]");
    if (args->frame_step < 1)
      throw std::invalid_argument("--frame-step = " + std::to_string(args->frame_step) +
                                  "; must be >= 1");
    if (!(args->validation_fraction >= 0.0 && args->validation_fraction < 1.0))
      throw std::invalid_argument("--validation-fraction = " +
                                  ShownNumber(args->validation_fraction) +
                                  "; must be in [0, 1)");
    const nlohmann::json kernels = nlohmann::json::parse(DescribeTrainingKernels());
    o.kernels = kernels.dump();
    o.demonstrations = nlohmann::json{{"frame", args->frame},
                                      {"frame_step", args->frame_step},
                                      {"action_stride", args->stride},
                                      {"validation_fraction", args->validation_fraction},
                                      {"goal_reached_only", args->goal_reached_only},
                                      {"expert_labels", args->expert_labels}}
                           .dump();
    // The data's files are checksummed (about half a second for the recipe's 147 MB)
    // but not parsed, so a checkpoint that cannot go on is refused now, not after the
    // data load.
    o.data = DescribeDatasetFiles(args->data);
    DiffusionPolicyTrainer::CheckResumable(o);

    const Dataset data = ReadDataset(args->data);
    if (data.num_steps() == 0)
      throw std::invalid_argument(args->data + ": the dataset has no recorded steps");
    const AgentModel reference = PaperAgentModel();
    if (args->expert_labels && data.info.policy != reference.policy->name())
      throw std::invalid_argument(args->data + "/meta.json: field 'policy' is '" +
                                  data.info.policy + "'; --expert-labels relabels data the " +
                                  reference.policy->name() + " policy generated");
    // The demonstrations redraw what the agent detected with the reference's cone at the
    // data's truth: data of another observation space would teach the policy obstacles
    // its own model never reported.
    // (Any dynamics and policy will do: the actions are the states' displacements.)
    const std::string space = reference.observation->space().name();
    if (data.info.observation_space != space)
      throw std::invalid_argument(args->data + "/meta.json: field 'observation_space' is '" +
                                  data.info.observation_space +
                                  "'; the demonstrations redraw detections with '" + space +
                                  "'");

    o.policy.body_fixed_sensor = true;
    for (const Trajectory& tr : data.trajectories)
      for (const AgentState& x : tr.states)
        if (std::abs(WrapAngle(x.psi - x.phi)) > 1e-9) o.policy.body_fixed_sensor = false;
    o.training_json = nlohmann::json{{"data", args->data},
                                     {"scenario", data.info.scenario},
                                     {"data_files", nlohmann::json::parse(o.data)},
                                     {"data_seed", data.info.seed},
                                     {"truth", data.info.truth},
                                     {"steps", o.steps},
                                     {"batch_size", o.batch_size},
                                     {"learning_rate", o.learning_rate},
                                     {"seed", o.seed},
                                     {"goal_reached_only", args->goal_reached_only},
                                     {"expert_labels", args->expert_labels},
                                     {"kernels", kernels}}
                          .dump();
    auto first_step = std::make_shared<int>(-1);  // a resumed run starts past 0
    o.progress = [first_step](int step, int total, double loss, double val, double elapsed) {
      if (*first_step < 0) *first_step = step - 1;
      if (step % 25 != 0 && step != total && std::isnan(val)) return;
      const double left = elapsed / std::max(1, step - *first_step) * (total - step);
      std::fprintf(stderr, "train-policy: step %d / %d  loss %.4f%s  %.0f s elapsed, ~%.0f s left\n",
                   step, total, loss,
                   std::isnan(val) ? "" : ("  validation " + std::to_string(val)).c_str(),
                   elapsed, left);
    };

    std::vector<uint32_t> train_ids, val_ids;
    SplitTrajectories(data.trajectories.size(), args->validation_fraction, args->seed, train_ids,
                      val_ids);
    if (args->goal_reached_only) {
      const size_t before = train_ids.size() + val_ids.size();
      train_ids = GoalReachingTrajectories(data, train_ids);
      val_ids = GoalReachingTrajectories(data, val_ids);
      if (train_ids.empty())
        throw std::invalid_argument(args->data + ": no training trajectory reached the goal");
      std::fprintf(stderr, "train-policy: %zu of %zu trajectories reached the goal\n",
                   train_ids.size() + val_ids.size(), before);
    }
    DemonstrationOptions d;
    d.observation = o.observation;
    d.action_stride = args->stride;
    d.horizon = args->horizon;
    d.frame_step = args->frame_step;
    d.expert_labels = args->expert_labels;
    const Demonstrations training = BuildDemonstrations(data, reference, d, train_ids);
    const Demonstrations validation =
        val_ids.empty() ? Demonstrations{} : BuildDemonstrations(data, reference, d, val_ids);
    std::fprintf(stderr, "train-policy: %zu training samples from %zu trajectories, %zu validation from %zu\n",
                 training.size(), train_ids.size(), validation.size(), val_ids.size());
    std::fprintf(stderr, "train-policy: kernels %s\n", kernels.dump().c_str());
    const std::string blas_core = kernels.at("openblas");
    const bool avx2_blas = blas_core == "Haswell" || blas_core == "Zen" || blas_core == "none";
    if (cap == TrainingKernels::kAvx2 && !avx2_blas)
      std::fprintf(stderr,
                   "train-policy: OpenBLAS runs its %s kernels here, not the AVX2 machines' "
                   "Haswell ones: set OPENBLAS_CORETYPE=Haswell for their bits\n",
                   blas_core.c_str());
    DiffusionPolicyTrainer::Summary summary;
    const DiffusionModel model = DiffusionPolicyTrainer(o).Train(training, validation, &summary);
    WriteDiffusionModel(args->out, model, args->force);
    const nlohmann::json report = {{"model", args->out},
                                   {"steps", summary.steps_done},
                                   {"resumed_from", summary.resumed_from},
                                   {"training_loss", summary.training_loss},
                                   {"validation_loss", summary.validation_loss},
                                   {"initial_validation_loss", summary.initial_validation_loss},
                                   {"training_samples", summary.training_samples},
                                   {"kernels", kernels},
                                   {"wall_seconds", summary.wall_seconds}};
    if (args->json) {
      std::printf("%s\n", report.dump(2).c_str());
    } else {
      std::printf("wrote %s: %d steps, validation loss %.4f (from %.4f), %.0f s\n",
                  args->out.c_str(), summary.steps_done, summary.validation_loss,
                  summary.initial_validation_loss, summary.wall_seconds);
    }
  });
}

}  // namespace glimpse::cli
