// glimpse: learn what an agent can perceive from how it moves.
//
//   glimpse demo                     simulate paper-obs-1, fit it with CEM, evaluate
//   glimpse simulate --scenario paper-obs-1 --out data/obs1
//   glimpse estimate --data data/obs1 --estimator cem --params r_obs,theta_obs --json
//   glimpse evaluate --data data/obs1 --estimate fit.json --json
//   glimpse train-policy --data data/policy --out policy.gdp
//   glimpse rollout --model policy.gdp --scenario paper-policy --trajectories 100 --json
#include <CLI/CLI.hpp>
#include <cstdio>
#include <exception>
#include <string>

#include "examples/cli/cli_common.h"
#include "models/error_text.h"

int main(int argc, char** argv) {
  CLI::App app{"glimpse: estimate what an agent can perceive from how it moves"};
  app.require_subcommand(1);
  glimpse::cli::AddDemoCommand(app);
  glimpse::cli::AddSimulateCommand(app);
  glimpse::cli::AddEstimateCommand(app);
  glimpse::cli::AddEvaluateCommand(app);
  glimpse::cli::AddTrainPolicyCommand(app);
  glimpse::cli::AddRolloutCommand(app);
  // An empty value ("--seed ''", "--out=") would be read as 0 or as no output at all.
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    const bool empty_assignment = arg.starts_with("--") && arg.ends_with("=");
    if (arg.empty() || empty_assignment) {
      std::fprintf(stderr, "glimpse: error: %s is given an empty value (see --help)\n",
                   empty_assignment ? arg.substr(0, arg.size() - 1).c_str()
                   : i > 1          ? argv[i - 1]
                                    : "the command");
      return 2;
    }
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == 0) return app.exit(e);  // --help: the help text, exit 0
    // One line, as every other error: CLI11's own exit() adds a second.
    std::fprintf(stderr, "glimpse: error: %s (see --help)\n", e.what());
    return e.get_exit_code();
  } catch (const std::exception& e) {
    // Messages quote users' text: escaped, a newline in it cannot split the line.
    std::fprintf(stderr, "glimpse: error: %s\n",
                 glimpse::Printable(e.what(), std::string::npos).c_str());
    return 1;
  }
  return 0;
}
