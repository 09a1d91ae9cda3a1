// glimpse demo: the main job on built-in data. Simulates a paper scenario, estimates
// (r_obs, theta_obs) with CEM, regenerates the trajectories with the estimate and
// prints truth, estimate, error and normalised Frechet distance.
#include <cstdio>
#include <memory>

#include "examples/cli/cli_common.h"
#include "inference/evaluation.h"
#include "inference/simulator.h"

namespace glimpse::cli {
namespace {

// The paper's Table II (normalised Frechet, mean +/- std) for paper-obs-1..4.
const std::map<std::string, std::pair<double, double>> kPaperFrechet = {
    {"paper-obs-1", {2.80, 6.12}}, {"paper-obs-2", {5.93, 13.67}},
    {"paper-obs-3", {1.29, 3.54}}, {"paper-obs-4", {1.43, 3.96}}};

}  // namespace

void AddDemoCommand(CLI::App& app) {
  struct Args {
    std::string scenario = "paper-obs-1";
    int trajectories = 500, threads = 0;
    uint64_t seed = 1;
  };
  auto args = std::make_shared<Args>();
  CLI::App* cmd = app.add_subcommand(
      "demo", "Simulate a paper scenario, estimate r_obs and theta_obs with CEM, evaluate");
  cmd->add_option("--scenario", args->scenario, "scenario (default paper-obs-1)");
  cmd->add_option("--trajectories", args->trajectories, "trajectories (default 500)");
  cmd->add_option("--seed", args->seed, "seed (default 1)")
      ->check(Unsigned());
  cmd->add_option("--threads", args->threads, "threads (default: all)");
  cmd->callback([args]() {
    Scenario scenario = MakeScenario(args->scenario);
    RequireTrajectories(args->trajectories);
    RequireThreads(args->threads);
    scenario.trajectories = args->trajectories;
    const AgentModel model = PaperAgentModel();
    SimulationOptions sim;
    sim.seed = args->seed;
    sim.threads = args->threads;
    sim.progress = [](size_t d, size_t t) { Progress("simulate", d, t); };
    auto data = std::make_shared<const Dataset>(SimulateScenario(scenario, model, sim));
    ProgressDone();

    FitOptions fit_options;
    fit_options.estimator_options.seed = args->seed;
    fit_options.likelihood.threads = args->threads;
    fit_options.estimator_options.progress = [](int it, int evals, double best) {
      std::fprintf(stderr, "estimate: iteration %d, %d evaluations, best %.10g\n", it, evals, best);
    };
    const FitResult fit = FitObservationModel(data, model, fit_options);

    EvaluationOptions eval;
    eval.threads = args->threads;
    eval.progress = [](size_t d, size_t t) { Progress("evaluate", d, t); };
    const EvaluationResult frechet = EvaluateEstimate(*data, model, fit.estimate.params, eval);
    ProgressDone();

    std::printf("scenario %s: %zu trajectories, %zu steps, seed %llu\n\n",
                scenario.name.c_str(), data->trajectories.size(), data->num_steps(),
                static_cast<unsigned long long>(args->seed));
    std::printf("| parameter | truth | estimate | error |\n|---|---|---|---|\n");
    for (const std::string& name : fit.estimated) {
      const int i = FindParameter(model.observation->parameters(), name);
      const double truth = fit.truth.at(name), e = fit.estimate.params[i];
      std::printf("| %s | %.6g | %.6f | %+.4f%% |\n", name.c_str(), truth, e,
                  100.0 * (e - truth) / truth);
    }
    std::printf("\nnormalised Frechet distance: %.3f +/- %.3f", frechet.mean, frechet.std);
    if (auto it = kPaperFrechet.find(scenario.name); it != kPaperFrechet.end())
      std::printf("  (paper: %.2f +/- %.2f)", it->second.first, it->second.second);
    std::printf("\n%s; engine setup %.2f s; marginalisation: %s\n",
                fit.estimate.summary.BriefReport().c_str(), fit.setup_seconds,
                fit.at_estimate.method().c_str());
  });
}

}  // namespace glimpse::cli
