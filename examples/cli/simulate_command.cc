// glimpse simulate: writes a dataset folder (models/dataset_io.h).
#include <cmath>
#include <cstdio>
#include <memory>
#include <tuple>
#include <utility>

#include "examples/cli/cli_common.h"
#include "inference/simulator.h"
#include "models/action_noise.h"
#include "models/dataset_io.h"
#include "models/error_text.h"

namespace glimpse::cli {

void AddSimulateCommand(CLI::App& app) {
  struct Args {
    std::string scenario, out;
    double r_obs = 0, theta_obs = 0, p_obs = 0, sigma_v = 0, sigma_omega = 0, lapse = 0;
    int trajectories = 500, threads = 0;
    uint64_t seed = 1;
    bool force = false;
  };
  auto args = std::make_shared<Args>();
  CLI::App* cmd = app.add_subcommand("simulate", "Simulate trajectories and write a dataset folder");
  auto* scenario = cmd->add_option("--scenario", args->scenario,
                                   "named scenario (paper-obs-1..4, paper-prob-1..4, paper-policy)");
  auto* r = cmd->add_option("--r-obs", args->r_obs, "cone range (custom scenario)");
  auto* t = cmd->add_option("--theta-obs", args->theta_obs, "cone half-angle, radians");
  auto* p = cmd->add_option("--p-obs", args->p_obs, "detection probability in [0, 1]");
  scenario->excludes(r)->excludes(t)->excludes(p);
  auto* n = cmd->add_option("--trajectories", args->trajectories, "number of trajectories (default 500)");
  cmd->add_option("--seed", args->seed, "seed of layouts, detections and noise (default 1)")
      ->check(Unsigned());
  cmd->add_option("--sigma-v", args->sigma_v, "generation noise on v (default 0: none)");
  cmd->add_option("--sigma-omega", args->sigma_omega, "generation noise on omega (default 0)");
  cmd->add_option("--lapse", args->lapse, "lapse probability of the generation noise (default 0)");
  cmd->add_option("--threads", args->threads, "threads (default: all)");
  cmd->add_option("--out", args->out, "dataset folder to create")->required();
  cmd->add_flag("--force", args->force, "replace an existing dataset folder");
  cmd->callback([args, scenario, r, t, p, n]() {
    Scenario s;
    if (!scenario->empty()) {
      s = MakeScenario(args->scenario);
    } else {
      if (r->empty() || t->empty() || p->empty())
        throw std::invalid_argument("simulate: give --scenario, or all of --r-obs --theta-obs --p-obs");
      s = PaperScenario(args->r_obs, args->theta_obs, args->p_obs);
    }
    if (!n->empty() || scenario->empty()) s.trajectories = args->trajectories;
    RequireTrajectories(args->trajectories);
    s.noise.sigma = {args->sigma_v, args->sigma_omega, 0.0};
    s.noise.lapse = args->lapse;
    const auto max_sigma = MaxRecordedSigma(s.world.bounds.diagonal(), s.h);
    for (const auto& [flag, sigma, max] :
         {std::tuple{"--sigma-v", args->sigma_v, max_sigma[0]},
          std::tuple{"--sigma-omega", args->sigma_omega, max_sigma[1]}}) {
      if (!(std::isfinite(sigma) && sigma >= 0))
        throw std::invalid_argument(std::string(flag) + " = " + ShownNumber(sigma) +
                                    "; must be finite and >= 0");
      if (sigma > 0.0 && sigma < kMinRecordedSigma)
        throw std::invalid_argument(std::string(flag) + " = " + ShownNumber(sigma) +
                                    "; must be 0 (none) or >= " +
                                    ShownNumber(kMinRecordedSigma));
      if (sigma > max)
        throw std::invalid_argument(std::string(flag) + " = " + ShownNumber(sigma) +
                                    "; must be <= " + ShownNumber(max) +
                                    " (one step's noise would cross the world, or wrap "
                                    "its turn past pi)");
    }
    if (!(args->lapse >= 0 && args->lapse < 1))
      throw std::invalid_argument("--lapse = " + ShownNumber(args->lapse) +
                                  "; must be in [0, 1)");
    RequireThreads(args->threads);
    // Fail before the work, not after it.
    CheckDatasetOutput(args->out, args->force);
    SimulationOptions options;
    options.seed = args->seed;
    options.threads = args->threads;
    options.progress = [](size_t d, size_t total) { Progress("simulate", d, total); };
    const Dataset data = SimulateScenario(s, PaperAgentModel(), options);
    ProgressDone();
    WriteDataset(data, args->out, args->force);
    std::printf("wrote %zu trajectories (%zu steps) to %s\n", data.trajectories.size(),
                data.num_steps(), args->out.c_str());
  });
}

}  // namespace glimpse::cli
