// glimpse evaluate: regenerates a dataset with estimated parameters and compares.
#include <cstdio>
#include <memory>

#include "examples/cli/cli_common.h"
#include "inference/evaluation.h"
#include "models/dataset_io.h"

namespace glimpse::cli {

void AddEvaluateCommand(CLI::App& app) {
  struct Args {
    std::string data, estimate;
    uint64_t seed = 1000003;
    int threads = 0;
    bool json = false;
  };
  auto args = std::make_shared<Args>();
  CLI::App* cmd = app.add_subcommand(
      "evaluate", "Normalised Frechet distance between a dataset and its regeneration");
  cmd->add_option("--data", args->data, "dataset folder")->required();
  cmd->add_option("--estimate", args->estimate,
                  "JSON file with an 'estimate' object (as written by estimate --out)")
      ->required();
  cmd->add_option("--seed", args->seed, "seed of the fresh detection draws (default 1000003)")
      ->check(Unsigned());
  cmd->add_option("--threads", args->threads, "threads (default: all)");
  cmd->add_flag("--json", args->json, "print one JSON object");
  cmd->callback([args]() {
    RequireThreads(args->threads);
    const Dataset data = ReadDataset(args->data);
    const AgentModel model = PaperAgentModel();
    RequireDataOfModel(data, model, args->data);
    std::vector<std::string> names;
    for (const auto& s : model.observation->parameters()) names.push_back(s.name);
    const std::vector<double> params =
        ParametersFromEstimateFile(args->estimate, names, data.info.truth);
    RequireModelParameters(model, params,
                           args->estimate + ": field 'estimate' (with the dataset's truth)");
    EvaluationOptions options;
    options.seed = args->seed;
    options.threads = args->threads;
    options.progress = [](size_t d, size_t t) { Progress("evaluate", d, t); };
    const EvaluationResult r = EvaluateEstimate(data, model, params, options);
    ProgressDone();
    if (args->json) {
      nlohmann::json j = {{"frechet_normalized", {{"mean", r.mean}, {"std", r.std}}},
                          {"trajectories", data.trajectories.size()},
                          {"seed", args->seed}};
      std::printf("%s\n", j.dump(2).c_str());
    } else {
      std::printf("normalised Frechet distance over %zu trajectories: %.3f +/- %.3f\n",
                  data.trajectories.size(), r.mean, r.std);
    }
  });
}

}  // namespace glimpse::cli
