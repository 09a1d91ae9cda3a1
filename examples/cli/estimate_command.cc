// glimpse estimate: fits observation parameters to a dataset folder.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <memory>
#include <stdexcept>

#include "examples/cli/cli_common.h"
#include "models/atomic_output.h"
#include "models/dataset_io.h"

namespace glimpse::cli {
namespace {

// What --force may replace: a result this command wrote (a JSON object with the
// "estimate" object and "log_likelihood" every result has), not any file at the path.
bool IsEstimateFile(const std::string& path) {
  try {
    std::ifstream in(path);
    const nlohmann::json j = nlohmann::json::parse(in);
    return j.is_object() && j.contains("estimate") && j["estimate"].is_object() &&
           j.contains("log_likelihood");
  } catch (const std::exception&) {
    return false;
  }
}

}  // namespace

void AddEstimateCommand(CLI::App& app) {
  struct Args {
    std::string data, estimator = "cem", params = "r_obs,theta_obs", out, bounds, start;
    uint64_t seed = 1;
    uint64_t bootstrap_seed = 1;
    int max_evaluations = 2000, threads = 0, bootstrap = 0;
    bool json = false, force = false;
  };
  auto args = std::make_shared<Args>();
  CLI::App* cmd = app.add_subcommand("estimate", "Estimate observation parameters from a dataset");
  cmd->add_option("--data", args->data, "dataset folder")->required();
  cmd->add_option("--estimator", args->estimator, "estimator (default cem)");
  cmd->add_option("--params", args->params,
                  "comma-separated parameters to estimate (default r_obs,theta_obs); the "
                  "others are fixed at the dataset's truth");
  cmd->add_option("--bounds", args->bounds,
                  "search bounds, e.g. r_obs=20:90,theta_obs=0.2:1 (default: the model's)");
  cmd->add_option("--start", args->start, "start values, e.g. r_obs=50 (default: mid-bounds)");
  cmd->add_option("--seed", args->seed, "estimator seed (default 1)")
      ->check(Unsigned());
  cmd->add_option("--max-evaluations", args->max_evaluations, "objective budget (default 2000)");
  cmd->add_option("--threads", args->threads, "threads (default: all)");
  cmd->add_option("--bootstrap", args->bootstrap,
                  "also give 95% percentile intervals from this many bootstrap replicates "
                  "over trajectories (>= 2; default 0: none)");
  cmd->add_option("--bootstrap-seed", args->bootstrap_seed,
                  "seed of the bootstrap's resampling (default 1)")
      ->check(Unsigned());
  cmd->add_option("--out", args->out, "also write the JSON result to this file");
  cmd->add_flag("--force", args->force, "replace an existing --out file");
  cmd->add_flag("--json", args->json, "print one JSON object instead of a table");
  cmd->callback([args]() {
    if (!args->out.empty()) CheckFileOutput(args->out, args->force, IsEstimateFile);
    RequireThreads(args->threads);
    // Each replicate is a whole fit: 10^4 is hours already; 2^31 - 1 took memory
    // without bound before any replicate ran.
    if (args->bootstrap < 0 || args->bootstrap > 10000)
      throw std::invalid_argument("--bootstrap = " + std::to_string(args->bootstrap) +
                                  "; must be in [0, 10000]");
    auto data = std::make_shared<const Dataset>(ReadDataset(args->data));
    const AgentModel model = PaperAgentModel();
    RequireDataOfModel(*data, model, args->data);
    FitOptions options;
    options.estimator = args->estimator;
    options.parameters = SplitList(args->params);
    for (const ParameterSpec& s : model.observation->parameters())
      if (std::find(options.parameters.begin(), options.parameters.end(), s.name) ==
              options.parameters.end() &&
          !data->info.truth.count(s.name))
        throw std::invalid_argument(args->data + "/meta.json: field 'truth." + s.name +
                                    "' is missing, and " + s.name +
                                    " is not in --params: estimate it too");
    options.bounds = ParseBounds(args->bounds);
    options.start = ParseValues(args->start);
    options.estimator_options.seed = args->seed;
    options.estimator_options.max_evaluations = args->max_evaluations;
    options.estimator_options.progress = [](int it, int evals, double best) {
      std::fprintf(stderr, "estimate: iteration %d, %d evaluations, best log-likelihood %.10g\n",
                   it, evals, best);
    };
    options.likelihood.threads = args->threads;
    options.bootstrap = args->bootstrap != 0;
    options.bootstrap_options.replicates = args->bootstrap;
    options.bootstrap_options.seed = args->bootstrap_seed;
    MakeEstimator(options.estimator);  // unknown names fail before the engine is built
    const FitResult fit = FitObservationModel(data, model, options);
    if (!std::isfinite(fit.estimate.log_likelihood))
      throw std::runtime_error(args->data + ": no parameter value in the bounds gives a finite "
                               "log-likelihood (" + fit.estimate.summary.message +
                               "); nothing written");
    const nlohmann::json j = FitToJson(fit, data->trajectories.size());
    if (!args->out.empty())
      WriteFileAtomically(args->out, j.dump(2) + "\n", args->force, IsEstimateFile);
    if (args->json) {
      std::printf("%s\n", j.dump(2).c_str());
      return;
    }
    // The bootstrap column only when it was asked for: the default table is unchanged.
    const bool boot = !fit.bootstrap.intervals.empty();
    auto intervals = [boot](std::string profile, const std::string& bootstrap) {
      if (boot) profile.resize(std::max<size_t>(profile.size() + 2, 40), ' ');
      return boot ? profile + bootstrap : profile;
    };
    std::printf("%-10s %14s %14s %12s   %s\n", "parameter", "truth", "estimate", "error",
                intervals("95% interval", "bootstrap 95% interval (se)").c_str());
    for (size_t k = 0; k < fit.estimated.size(); ++k) {
      const std::string& name = fit.estimated[k];
      const double e = j["estimate"][name].get<double>();
      const auto t = fit.truth.find(name);
      char interval[96] = "-";
      if (k < fit.estimate.intervals.size())
        std::snprintf(interval, sizeof interval, "[%.8g, %.8g]", fit.estimate.intervals[k].first,
                      fit.estimate.intervals[k].second);
      char bootstrap[128] = "";
      if (boot)
        std::snprintf(bootstrap, sizeof bootstrap, "[%.8g, %.8g] (%.3g)",
                      fit.bootstrap.intervals[k].first, fit.bootstrap.intervals[k].second,
                      fit.bootstrap.standard_errors[k]);
      const std::string columns = intervals(interval, bootstrap);
      if (t != fit.truth.end())
        std::printf("%-10s %14.6f %14.6f %+11.4f%%   %s\n", name.c_str(), t->second, e,
                    100.0 * (e - t->second) / t->second, columns.c_str());
      else
        std::printf("%-10s %14s %14.6f %12s   %s\n", name.c_str(), "-", e, "-", columns.c_str());
    }
    std::printf("%s\n", fit.estimate.summary.BriefReport().c_str());
    if (fit.profile_improvement > 0.0)
      std::printf("the profile intervals found a point %.6g nats more likely than the "
                  "estimator's; that point is the estimate above\n",
                  fit.profile_improvement);
    if (boot) std::printf("%s\n", fit.bootstrap.BriefReport().c_str());
    std::printf("wall time %.2f s: engine setup %.2f s, estimator %.2f s, intervals %.2f s",
                fit.total_seconds, fit.setup_seconds, fit.estimate.summary.wall_seconds,
                fit.uncertainty_seconds);
    if (boot) std::printf(", bootstrap %.2f s", fit.bootstrap_seconds);
    std::printf("\n");
  });
}

}  // namespace glimpse::cli
