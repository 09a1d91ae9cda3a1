// A trained diffusion policy in one file: what it was trained for, how its actions and
// observations are encoded, and its (EMA) weights. Loads without LibTorch or the
// training code.
//
// Format, little-endian:
//   8 bytes  "GLMPSDP\n"            magic
//   uint32   format version          (kDiffusionModelFormatVersion)
//   uint64   header length H
//   H bytes  JSON header: "unet", "observation", "normalizer", "policy", "training",
//            and "tensors": [{"name", "shape", "offset"}] with offsets in floats
//   float32  the tensors' values, concatenated
// A file of another version, of a shape its header does not describe, or cut short is
// refused with an error naming the file and what is wrong.
// "unet" holds the UnetConfig fields by name; "conditioning" ("film" or
// "cross_attention", with "attention_heads", "cond_tokens" and "token_dim" for the
// latter) came later within version 1: a file without it is FiLM, one naming another
// conditioning is refused. So did "observation"'s "frame" ("world", "agent" or
// "goal"): a file without it is world.
#pragma once

#include <string>

#include "models/diffusion/action_normalizer.h"
#include "models/diffusion/float_tensor.h"
#include "models/diffusion/observation_encoder.h"
#include "models/diffusion/unet_config.h"

namespace glimpse {

inline constexpr uint32_t kDiffusionModelFormatVersion = 1;

// The most simulation steps one action may span: a plan covers stride x horizon steps,
// counted in int.
inline constexpr int kMaxActionStride = 1 << 16;

// How the policy turns its network into actions.
struct DiffusionPolicyConfig {
  // Actions are displacements (dx, dy, dpsi) over action_stride simulation steps: the
  // paper's output. Heading follows the direction of motion.
  int action_stride = 4;
  // The sensor turns with the body (psi == phi throughout the demonstrations, as on the
  // unicycle): phi follows psi. Otherwise phi follows the direction of motion.
  bool body_fixed_sensor = true;
  int executed_actions = 8;      // of the horizon, executed before planning again
  int diffusion_steps = 100;     // training steps of the noise schedule
  std::string sampler = "hybrid";  // default for roll-outs (noise_schedule.h names)
  bool operator==(const DiffusionPolicyConfig&) const = default;
};

struct DiffusionModel {
  UnetConfig unet;
  ObservationEncoderConfig observation;
  ActionNormalizer normalizer;
  DiffusionPolicyConfig policy;
  std::string training_json = "{}";  // what it was trained on and how (free-form JSON)
  TensorMap weights;

  // Names the first inconsistency (cond_dim vs the encoder, action_dim vs the
  // normaliser, executed_actions vs horizon, ...).
  bool IsValid(std::string* why) const;
};

// Throws std::runtime_error naming `path` (and the field) on any failure; an existing
// file is replaced only with overwrite and only if it is a model file itself
// (IsDiffusionModelFile). The write is atomic.
void WriteDiffusionModel(const std::string& path, const DiffusionModel& model,
                         bool overwrite);

// Whether the file at `path` starts with the model file's magic bytes.
bool IsDiffusionModelFile(const std::string& path);
DiffusionModel ReadDiffusionModel(const std::string& path);

}  // namespace glimpse
