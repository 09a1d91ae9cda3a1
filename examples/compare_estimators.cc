// Every estimator on one dataset, through the C++ API.
//
//   1. simulate paper scenario 1 (fewer trajectories, to run in seconds);
//   2. fit (r_obs, theta_obs) with each estimator and chain;
//   3. print error, 95% interval, evaluations and time side by side.
//
//   build/examples/compare_estimators [trajectories]
#include <cstdio>
#include <memory>

#include "estimators/observation_fit.h"
#include "examples/example_arguments.h"
#include "inference/simulator.h"

int main(int argc, char** argv) {
  using namespace glimpse;
  // Step 1: the data.
  Scenario scenario = MakeScenario("paper-obs-1");
  scenario.trajectories = examples::TrajectoriesArgument(argc, argv, 100);
  SimulationOptions sim;
  sim.seed = 3;
  auto data =
      std::make_shared<const Dataset>(SimulateScenario(scenario, PaperAgentModel(), sim));

  // Steps 2 and 3: every estimator behind the one interface.
  std::printf("%-12s %12s %12s %28s %6s %8s\n", "estimator", "r_obs err", "theta err",
              "r_obs 95% interval", "evals", "seconds");
  for (const std::string name :
       {"cem", "bo", "profile", "ceres", "cem+profile", "cem+ceres", "bo+ceres"}) {
    FitOptions options;
    options.estimator = name;
    options.estimator_options.seed = 1;
    const FitResult fit = FitObservationModel(data, PaperAgentModel(), options);
    const auto& p = fit.estimate.params;
    char interval[64];
    std::snprintf(interval, sizeof interval, "[%.4f, %.4f]", fit.estimate.intervals[0].first,
                  fit.estimate.intervals[0].second);
    std::printf("%-12s %+11.4f%% %+11.4f%% %28s %6d %8.2f\n", name.c_str(),
                100.0 * (p[0] / 55.0 - 1.0), 100.0 * (p[1] / 0.392 - 1.0), interval,
                fit.estimate.summary.evaluations, fit.estimate.summary.wall_seconds);
  }
  return 0;
}
