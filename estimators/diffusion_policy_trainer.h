// Behaviour cloning of a diffusion policy: estimating the policy's parameters theta_pi
// from demonstrations, as the observation estimators estimate theta (LibTorch).
//
// Loss: E || eps - eps_theta(sqrt(abar_t) a + sqrt(1 - abar_t) eps, t, o) ||^2 over
// samples (o, a) drawn uniformly across the training trajectories' frames, t uniform
// on [0, T), eps ~ N(0, I), actions min-max normalised (action_normalizer.h). AdamW with
// a linear warm-up and a cosine decay; an exponential moving average of the weights
// (decay 1 - (1 + step)^-0.75, capped) is what the saved model holds.
//
// Reproducible and resumable: the batch of step k is a pure function of (seed, k), and
// a checkpoint holds the weights, their average, AdamW's moments and k, so a run stopped
// at any checkpoint and resumed ends bit-identical to an uninterrupted one (same thread
// count).
//
//   DiffusionPolicyTrainer::Options options;  options.steps = 4000;
//   DiffusionPolicyTrainer trainer(options);
//   DiffusionModel model = trainer.Train(training, validation, &summary);
#pragma once

#include <cstdint>
#include <functional>
#include <string>

#include "inference/demonstrations.h"
#include "models/diffusion/diffusion_model_file.h"

namespace glimpse {

class DiffusionPolicyTrainer {
 public:
  struct Options {
    // cond_dim is taken from the demonstrations; cross-attention's cond_tokens = 0
    // becomes observation.observation_steps (one memory token a frame).
    UnetConfig unet;
    ObservationEncoderConfig observation;  // recorded in the model; must match the demos
    DiffusionPolicyConfig policy;
    int steps = 4000;             // optimiser steps
    int batch_size = 256;
    double learning_rate = 5e-4;  // peak, after warm-up
    int warmup_steps = 200;
    double weight_decay = 1e-6;
    double ema_max_decay = 0.9999;
    int validation_every = 250;   // steps between validation losses and checkpoints
    int validation_samples = 2048;
    uint64_t seed = 1;
    int threads = 0;              // LibTorch intra-op threads; 0: all hardware threads
    // Keep the memory each step frees for the next (models/diffusion/torch/heap_reuse.h):
    // 2.5 times as fast for cross-attention here; process-wide, and the heap keeps its peak.
    bool keep_freed_memory = true;
    // OpenBLAS's own threads for the products LibTorch hands it
    // (models/diffusion/torch/blas_threads.h): one keeps its spinning pool off the cores
    // LibTorch's threads use (1.3 to 1.4 times the steps a second at two threads here)
    // and makes the bits independent of the core count; 0 leaves the pool as it is.
    // Process-wide.
    int blas_threads = 1;
    std::string checkpoint_path;  // empty: no checkpoints
    bool resume = false;          // continue from checkpoint_path
    // Which kernels the run's products take (DescribeTrainingKernels(),
    // models/diffusion/torch/training_kernels.h), kept in the checkpoint: other kernels
    // give other bits, so a resume under different ones is refused (a checkpoint made
    // before this was kept resumes under any). Empty: not checked.
    std::string kernels;
    // How the demonstrations were made from the data (the frame, which frames, which
    // labels: whatever the caller knows that the options above do not say), kept in the
    // checkpoint and compared on resume like the kernels. Empty: not checked.
    std::string demonstrations;
    // What the demonstrations were made from (for the CLI, DescribeDatasetFiles() of the
    // data folder: each file's size and CRC-32), kept and compared like the kernels, so
    // a resume from other data of the same size is refused too. Empty: not checked.
    std::string data;
    std::string training_json = "{}";  // recorded in the model
    // Called after every step with (step, steps, training loss, validation loss or
    // NaN, seconds elapsed).
    std::function<void(int, int, double, double, double)> progress;

    bool IsValid(std::string* why) const;
  };

  struct Summary {
    int steps_done = 0;
    int resumed_from = 0;        // the step the run continued from (0: fresh)
    double training_loss = 0.0;  // mean over the last validation_every steps
    double validation_loss = 0.0;  // of the averaged weights, on fixed draws
    double initial_validation_loss = 0.0;
    double wall_seconds = 0.0;
    size_t training_samples = 0, validation_samples = 0;
  };

  explicit DiffusionPolicyTrainer(Options options);

  // Throws std::invalid_argument on empty or mismatched demonstrations, and
  // std::runtime_error naming the checkpoint file if it cannot be read or written or
  // was made with other options, kernels, demonstrations or data.
  DiffusionModel Train(const Demonstrations& training, const Demonstrations& validation,
                       Summary* summary) const;

  // Refuses, as Train() would, a resume from options.checkpoint_path that cannot go on:
  // no file, an unreadable one, or one made with other options, kernels,
  // demonstrations or data. Everything is compared but the training set's size, which needs
  // the demonstrations (Train() compares that too). For callers that build the
  // demonstrations first, so that a refusal comes before minutes of loading, not
  // after. Does nothing unless resuming.
  static void CheckResumable(const Options& options);

 private:
  Options options_;
};

// Whether the file at `path` is a checkpoint the trainer wrote (a LibTorch archive with
// the trainer's fingerprint; any other zip file is not): the only kind of file a new
// run may replace there.
bool IsCheckpointFile(const std::string& path);

}  // namespace glimpse
