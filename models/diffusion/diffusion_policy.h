// The diffusion policy at run time: a trained model (diffusion_model_file.h) turned
// into action chunks by the Eigen forward pass (unet_forward.h), without LibTorch.
//
// One decision: encode the last observation frames (observation_encoder.h), start from
// x ~ N(0, I) over horizon x 3, run the sampler's plan (noise_schedule.h), unnormalise:
// horizon displacements (dx, dy, dpsi), each over action_stride simulation steps, of
// which the caller executes the first executed_actions. Randomness is an input: the
// caller passes the standard normal draws (NormalsPerDecision() of them), so a roll-out
// is a pure function of its seed; a temperature below 1 scales them down. With
// samples K > 1 each decision draws K plans from the same observation and carries out
// their consensus (the medoid, or the mean), which damps the sampler's spread between
// decisions without leaving the learned distribution as a lower temperature does.
//
//   DiffusionPolicy policy(ReadDiffusionModel("policy.gdp"), "hybrid");
//   std::vector<float> normals(policy.NormalsPerDecision()), actions(policy.ActionsSize());
//   policy.Plan(history, normals, actions);
#pragma once

#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "models/diffusion/diffusion_model_file.h"
#include "models/diffusion/noise_schedule.h"
#include "models/diffusion/observation_encoder.h"
#include "models/diffusion/unet_forward.h"

namespace glimpse {

class DiffusionPolicy {
 public:
  // How K > 1 plans of one decision become the one carried out. The medoid is the plan
  // with the least summed Euclidean distance (over the whole normalised plan) to the
  // others, the lowest index among ties: always one the network drew, so where the
  // plans split between passing an obstacle on the left and on the right it keeps the
  // majority's side. The mean averages them element by element, which can land between
  // two such modes.
  enum class Consensus { kMedoid, kMean };

  // `sampler` empty: the model's default; `executed_actions` 0: the model's (replanning
  // more often reacts sooner to newly detected obstacles, at more decisions per
  // roll-out). Throws std::invalid_argument on an invalid model, an unknown sampler
  // or executed_actions outside [0, horizon].
  //
  // `temperature` scales every normal draw of the sampler (the starting sample and the
  // DDPM steps' noise), as Diffuser's low-temperature sampling does (Janner et al.
  // 2022): 1 samples the learned distribution, 0 gives the deterministic decision
  // that follows the mean path from x = 0 (DDIM steps are then exact, DDPM steps add
  // nothing). Must be finite and >= 0.
  //
  // `samples` plans a decision (>= 1), combined by `consensus`; 1 is plain sampling.
  //
  // `precision`: the forward pass's convolution weights as trained, or rounded to half
  // precision for half the memory traffic a pass (unet_forward.h).
  explicit DiffusionPolicy(DiffusionModel model, const std::string& sampler = "",
                           int executed_actions = 0, double temperature = 1.0,
                           int samples = 1, Consensus consensus = Consensus::kMedoid,
                           WeightPrecision precision = WeightPrecision::kFloat);

  // An ensemble of models.size() >= 1 models (above), which must agree on the
  // observation encoding, the policy settings, the horizon and the action dimension
  // (their normalisers may differ); samples >= models.size(), so each model draws at
  // least one plan a decision. One model is the constructor above, to the bit. The
  // sampler's default is the first model's. Throws std::invalid_argument naming the
  // model (by index) and the field that differs.
  DiffusionPolicy(std::vector<DiffusionModel> models, const std::string& sampler,
                  int executed_actions, double temperature, int samples, Consensus consensus,
                  WeightPrecision precision);

  // The first model of an ensemble.
  const DiffusionModel& model() const { return *members_.front().model; }
  int models() const { return static_cast<int>(members_.size()); }
  const std::vector<SamplerStep>& plan() const { return plan_; }
  double temperature() const { return temperature_; }
  int samples() const { return samples_; }
  Consensus consensus() const { return consensus_; }
  WeightPrecision precision() const { return members_.front().net.precision(); }
  // Sample s of a decision uses draws [s * NormalsPerSample(), (s + 1) * NormalsPerSample()).
  int NormalsPerSample() const { return (static_cast<int>(plan_.size()) + 1) * ActionsSize(); }
  int NormalsPerDecision() const { return samples_ * NormalsPerSample(); }
  int ActionsSize() const { return model().unet.horizon * model().unet.action_dim; }

  // Writes ActionsSize() floats: the planned displacements, raw units, in the world
  // frame whatever frame the model works in. Not thread-safe
  // (scratch buffers): copy the policy per thread; copies share the model.
  void Plan(std::span<const ObservationFrame> history, std::span<const float> normals,
            std::span<float> actions);

  // Several decisions at once (one a roll-out, say), decision i from histories[i]:
  // normals holds NormalsPerDecision() floats a decision and actions ActionsSize(),
  // decision after decision. The network runs them (and their samples) as one batch,
  // which reads its weights once for all of them; each decision gets the same bits as
  // Plan alone.
  void PlanBatch(std::span<const std::span<const ObservationFrame>> histories,
                 std::span<const float> normals, std::span<float> actions);

 private:
  struct Member {
    std::shared_ptr<const DiffusionModel> model;
    UnetForward net;
  };

  // The consensus of one decision's samples (samples_ plans, one after another) in
  // normalised units.
  void Combine(std::span<const float> plans, std::span<float> out) const;

  std::vector<Member> members_;
  NoiseSchedule schedule_;
  std::vector<SamplerStep> plan_;
  float temperature_;
  int samples_;
  Consensus consensus_;
  std::vector<float> encoded_, cond_, eps_, scaled_, drawn_, member_x_;
  std::vector<size_t> rows_;
};

// "medoid" or "mean"; throws std::invalid_argument naming the accepted values.
DiffusionPolicy::Consensus ConsensusFromName(std::string_view name);
const char* ConsensusName(DiffusionPolicy::Consensus consensus);

}  // namespace glimpse
