// glimpse rollout: drive the agent with a trained diffusion policy on new layouts,
// next to the reference policy on the same layouts (inference/policy_rollout.h).
#include <cstdio>
#include <memory>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "examples/cli/cli_common.h"
#include "inference/policy_rollout.h"
#include "inference/simulator.h"
#include "models/atomic_output.h"
#include "models/dataset_io.h"
#include "models/error_text.h"

namespace glimpse::cli {

void AddRolloutCommand(CLI::App& app) {
  struct Args {
    std::vector<std::string> models;
    std::string scenario = "paper-policy", sampler, out, consensus = "medoid";
    std::string weights = "float";
    int trajectories = 100, threads = 0, executed = 0, batch = 8, samples = 1;
    double temperature = 1.0;
    double r_obs = 0, theta_obs = 0, p_obs = 0, agent_radius = 0;
    uint64_t seed = 1000, first_layout = 0;
    bool json = false, force = false;
  };
  auto args = std::make_shared<Args>();
  CLI::App* cmd = app.add_subcommand(
      "rollout", "Roll out a trained diffusion policy beside the reference policy");
  cmd->add_option("--model", args->models,
                  "model file (glimpse train-policy); repeated, an ensemble: sample s of a "
                  "decision is drawn by model s % models (needs --samples >= models)")
      ->required();
  cmd->add_option("--scenario", args->scenario, "scenario of the layouts (default paper-policy)");
  cmd->add_option("--trajectories", args->trajectories, "roll-outs (default 100)");
  auto* r = cmd->add_option("--r-obs", args->r_obs, "observation range (default: the scenario's)");
  auto* t = cmd->add_option("--theta-obs", args->theta_obs, "observation half-angle, radians");
  auto* p = cmd->add_option("--p-obs", args->p_obs, "detection probability");
  cmd->add_option("--seed", args->seed, "seed of layouts, detections and diffusion noise (default 1000)")
      ->check(Unsigned());
  cmd->add_option("--first-layout", args->first_layout,
                  "index of the first layout of the seed to roll out (default 0): "
                  "--first-layout 83 --trajectories 1 is layout 83 of a 100-layout run");
  cmd->add_option("--sampler", args->sampler, "ddpm, ddim-K, hybrid, hybrid-K-M (default: the model's)");
  cmd->add_option("--temperature", args->temperature,
                  "scale of the sampler's normal draws: 1 samples the learned distribution, "
                  "0 is the deterministic mean path (default 1)");
  cmd->add_option("--samples", args->samples,
                  "plans drawn a decision; more than 1 carries out their --consensus "
                  "(default 1)");
  cmd->add_option("--consensus", args->consensus,
                  "medoid (the drawn plan nearest the others) or mean (default medoid)");
  cmd->add_option("--weights", args->weights,
                  "float (as trained) or half: the network's convolution weights rounded to "
                  "half precision, half the memory a forward pass reads (default float)");
  cmd->add_option("--executed-actions", args->executed,
                  "actions executed per decision (default: the model's)");
  cmd->add_option("--agent-radius", args->agent_radius, "agent radius for collisions (default 0)");
  cmd->add_option("--threads", args->threads, "threads (default: all)");
  cmd->add_option("--batch", args->batch,
                  "roll-outs a thread plans for as one batch; changes no result, only the "
                  "speed (default 8)");
  cmd->add_option("--out", args->out,
                  "also write the learned roll-outs as a dataset folder (the reference's: "
                  "glimpse simulate with the same --seed)");
  cmd->add_flag("--force", args->force, "replace an existing --out folder");
  cmd->add_flag("--json", args->json, "print one JSON object");
  cmd->callback([args, r, t, p]() {
    Scenario scenario = MakeScenario(args->scenario);
    if (!r->empty()) scenario.truth["r_obs"] = args->r_obs;
    if (!t->empty()) scenario.truth["theta_obs"] = args->theta_obs;
    if (!p->empty()) scenario.truth["p_obs"] = args->p_obs;
    RequireTrajectories(args->trajectories);
    const double diagonal = scenario.world.bounds.diagonal();
    if (!(args->agent_radius >= 0 && args->agent_radius <= diagonal))
      throw std::invalid_argument("--agent-radius = " + ShownNumber(args->agent_radius) +
                                  "; must be in [0, the world's diagonal " +
                                  ShownNumber(diagonal) + "]");
    PaperAgentModel().observation->Bind(ParametersFromMap(PaperAgentModel(), scenario.truth));
    if (args->executed < 0)
      throw std::invalid_argument("--executed-actions = " + std::to_string(args->executed) +
                                  "; must be >= 1 (or 0: the model's)");
    RequireThreads(args->threads);
    if (args->batch < 1)
      throw std::invalid_argument("--batch = " + std::to_string(args->batch) + "; must be >= 1");
    // A dataset's trajectory i draws its detections as trajectory i, so a folder of
    // layouts that start elsewhere would be re-read with the wrong draws.
    if (!args->out.empty() && args->first_layout != 0)
      throw std::invalid_argument("--out writes layouts from 0: drop --first-layout " +
                                  std::to_string(args->first_layout) + " or --out");
    // Fail before the work, not after it.
    if (!args->out.empty()) CheckDatasetOutput(args->out, args->force);
    if (args->samples < 1 || args->samples > 256)
      throw std::invalid_argument("--samples = " + std::to_string(args->samples) +
                                  "; must be in [1, 256]");
    const DiffusionPolicy::Consensus consensus = ConsensusFromName(args->consensus);
    const WeightPrecision precision = WeightPrecisionFromName(args->weights);
    std::vector<DiffusionModel> models;
    for (const std::string& path : args->models) {
      models.push_back(ReadDiffusionModel(path));
      // Each file on its own first, with its own sampler and settings, so that an
      // error in the file names it; the flags' errors come from the policy below.
      try {
        const DiffusionPolicy alone(models.back(), "", 0, 1.0, 1, consensus, precision);
      } catch (const std::exception& e) {
        throw std::runtime_error(path + ": " + e.what());
      }
    }
    const DiffusionPolicy policy(std::move(models), args->sampler, args->executed,
                                 args->temperature, args->samples, consensus, precision);
    RolloutOptions options;
    options.seed = args->seed;
    options.trajectories = args->trajectories;
    options.first_layout = args->first_layout;
    options.agent_radius = args->agent_radius;
    options.threads = args->threads;
    options.batch = args->batch;
    options.keep_trajectories = !args->out.empty();
    options.progress = [](size_t d, size_t total) { Progress("rollout", d, total); };
    const PolicyComparison c = [&] {
      try {
        return CompareWithReference(scenario, policy, options);
      } catch (const std::runtime_error& e) {
        // A policy that planned nonsense: name the file that holds it.
        std::string files;
        for (const std::string& path : args->models) files += (files.empty() ? "" : ", ") + path;
        throw std::runtime_error(files + ": " + e.what());
      }
    }();
    ProgressDone();
    if (!args->out.empty()) {
      Dataset rollouts;
      rollouts.info.scenario = args->scenario;
      rollouts.info.seed = args->seed;
      rollouts.info.h = scenario.h;
      rollouts.info.max_steps = scenario.max_steps;
      rollouts.info.policy = "diffusion";
      // The states follow the planned displacements, not unicycle controls.
      rollouts.info.dynamics = "displacement";
      rollouts.info.truth = scenario.truth;
      rollouts.trajectories = c.learned_trajectories;
      WriteDataset(rollouts, args->out, args->force);
    }
    auto rates = [](const RolloutSummary& s) {
      return nlohmann::json{{"goal_rate", s.goal_rate},
                            {"collision_rate", s.collision_rate},
                            {"proximity_rate", s.proximity_rate},
                            {"left_world_rate", s.left_world_rate}};
    };
    int reached = 0, start_clear = 0;
    for (const TrajectoryMetrics& m : c.reference_metrics) {
      reached += m.reached_goal;
      start_clear += !m.started_in_obstacle;
    }
    // Per roll-out outcomes, so a reader can tell which layouts carry the mean.
    auto outcomes = [](nlohmann::json& j, const std::vector<TrajectoryMetrics>& metrics) {
      std::vector<bool> goal, collided, left, started_in;
      for (const TrajectoryMetrics& m : metrics) {
        goal.push_back(m.reached_goal);
        collided.push_back(m.collided);
        left.push_back(m.left_world);
        started_in.push_back(m.started_in_obstacle);
      }
      j["reached_goal"] = goal;
      j["collided"] = collided;
      j["left_world"] = left;
      j["started_in_obstacle"] = started_in;
    };
    if (args->json) {
      nlohmann::json j = rates(c.learned);
      outcomes(j, c.learned_metrics);
      j["frechet_normalized"] = {
          {"mean", c.frechet_mean},
          {"std", c.frechet_std},
          {"per_trajectory", c.frechet},
          {"where_reference_reached_goal",
           {{"mean", c.frechet_mean_reference_reached},
            {"std", c.frechet_std_reference_reached},
            {"trajectories", reached}}},
          {"where_start_clear",
           {{"mean", c.frechet_mean_start_clear},
            {"std", c.frechet_std_start_clear},
            {"trajectories", start_clear}}},
          {"floor_reaching_goal",
           {{"mean", c.frechet_floor_at_goal_mean}, {"per_trajectory", c.frechet_floor_at_goal}}}};
      j["reference"] = rates(c.reference);
      outcomes(j["reference"], c.reference_metrics);
      j["trajectories"] = args->trajectories;
      j["observation"] = scenario.truth;
      j["sampler"] = args->sampler.empty() ? policy.model().policy.sampler : args->sampler;
      j["executed_actions"] = policy.model().policy.executed_actions;
      j["temperature"] = args->temperature;
      j["samples"] = args->samples;
      j["models"] = args->models;
      if (args->samples > 1) j["consensus"] = ConsensusName(consensus);
      j["weights"] = WeightPrecisionName(precision);
      j["decisions_per_second"] = c.decisions_per_second;
      j["batch"] = args->batch;  // speed only: no result depends on it
      j["seed"] = args->seed;
      j["first_layout"] = args->first_layout;
      std::printf("%s\n", j.dump(2).c_str());
      return;
    }
    std::printf("%d roll-outs on %s (r_obs %.4g, theta_obs %.4g, p_obs %.4g)\n",
                args->trajectories, args->scenario.c_str(), scenario.truth["r_obs"],
                scenario.truth["theta_obs"], scenario.truth["p_obs"]);
    std::printf("%-26s %12s %12s\n", "", "learned", "reference");
    std::printf("%-26s %12.3f %12s\n", "Frechet (normalised)", c.frechet_mean, "");
    std::printf("%-26s %12.3f %12s\n", "  std", c.frechet_std, "");
    const std::string split = "  where ref. reached (" + std::to_string(reached) + ")";
    std::printf("%-26s %12.3f %12s\n", split.c_str(), c.frechet_mean_reference_reached, "");
    const std::string clear = "  where start clear (" + std::to_string(start_clear) + ")";
    std::printf("%-26s %12.3f %12s\n", clear.c_str(), c.frechet_mean_start_clear, "");
    std::printf("%-26s %12.3f %12s\n", "  floor at the goal", c.frechet_floor_at_goal_mean, "");
    std::printf("%-26s %12.3f %12.3f\n", "goal rate", c.learned.goal_rate, c.reference.goal_rate);
    std::printf("%-26s %12.3f %12.3f\n", "collision rate", c.learned.collision_rate,
                c.reference.collision_rate);
    std::printf("%-26s %12.4f %12.4f\n", "proximity rate", c.learned.proximity_rate,
                c.reference.proximity_rate);
    std::printf("%-26s %12.3f %12.3f\n", "left the world", c.learned.left_world_rate,
                c.reference.left_world_rate);
  });
}

}  // namespace glimpse::cli
