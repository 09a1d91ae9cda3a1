// Shared pieces of the glimpse command line: parsing helpers, progress and printing.
// Commands are thin parse-call-print wrappers over the libraries.
#pragma once

#include <CLI/CLI.hpp>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "estimators/observation_fit.h"
#include "models/dataset.h"

namespace glimpse::cli {

// Registers each command on `app`.
void AddSimulateCommand(CLI::App& app);
void AddEstimateCommand(CLI::App& app);
void AddEvaluateCommand(CLI::App& app);
void AddDemoCommand(CLI::App& app);
void AddTrainPolicyCommand(CLI::App& app);
void AddRolloutCommand(CLI::App& app);

// "r_obs,theta_obs" -> {"r_obs", "theta_obs"}; rejects empty names.
std::vector<std::string> SplitList(const std::string& list);

// "r_obs=10:100,theta_obs=0.2:0.9" -> {name: (lo, hi)}; "r_obs=50" -> {name: 50}.
std::map<std::string, std::pair<double, double>> ParseBounds(const std::string& list);
std::map<std::string, double> ParseValues(const std::string& list);

// The check of an unsigned option (a seed): CLI11 would take "-1" as 2^64 - 1.
const CLI::Validator& Unsigned();

// Refuses a negative --threads (0 means every core), naming the flag.
// Far above any core count here; a million threads crashed OpenMP's pool.
inline constexpr int kMaxThreads = 1024;
void RequireThreads(int threads);

// --trajectories in [1, kMaxTrajectories]: 2^31 - 1 ended in std::bad_alloc, naming
// nothing. 10^5 paper trajectories hold about 3 x 10^8 states, some 10 GB.
inline constexpr int kMaxTrajectories = 100000;
void RequireTrajectories(int trajectories);

// Progress on stderr, overwritten in place when stderr is a terminal.
void Progress(const std::string& what, size_t done, size_t total);
void ProgressDone();

// A FitResult as the JSON object `glimpse estimate --json` prints; "bootstrap_interval",
// "bootstrap_standard_errors" and "bootstrap" appear only when the fit ran one.
nlohmann::json FitToJson(const FitResult& fit, size_t trajectories);

// Parameter vector for `model` from an estimate file's "estimate" object, filling the
// parameters it lacks from the dataset's truth. Throws naming the file and field.
std::vector<double> ParametersFromEstimateFile(const std::string& path,
                                               const std::vector<std::string>& names,
                                               const std::map<std::string, double>& truth);

// Throws naming DIR/meta.json and the field unless the dataset was made by `model`'s
// kind of agent (its dynamics, observation space and policy: the likelihood and the
// regeneration score data only against those) and its truth, where the truth holds
// every parameter, is a point the model is defined at. The engine refuses other
// dynamics too (BuildStepCache), but without the file's name and only after the
// estimator was set up: this fails first and says where.
void RequireDataOfModel(const Dataset& data, const AgentModel& model, const std::string& dir);

// Throws naming `where` unless `params` is a point `model` is defined at (its Bind).
void RequireModelParameters(const AgentModel& model, const std::vector<double>& params,
                            const std::string& where);

}  // namespace glimpse::cli
