#include "examples/cli/cli_common.h"

#include <unistd.h>

#include <algorithm>
#include <charconv>
#include <cstdint>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "models/error_text.h"
#include "models/strict_json.h"

namespace glimpse::cli {

std::vector<std::string> SplitList(const std::string& list) {
  std::vector<std::string> out;
  size_t start = 0;
  while (start <= list.size()) {
    const size_t comma = list.find(',', start);
    const std::string item = list.substr(start, comma == std::string::npos ? comma : comma - start);
    if (item.empty()) throw std::invalid_argument("empty item in the list '" + list + "'");
    out.push_back(item);
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  return out;
}

namespace {

double ParseNumber(const std::string& text, const std::string& option, const std::string& item) {
  size_t used = 0;
  double v = 0.0;
  try {
    v = std::stod(text, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used != text.size() || text.empty() || !std::isfinite(v))
    throw std::invalid_argument(option + ": '" + item + "' needs finite numbers");
  return v;
}

std::pair<std::string, std::string> SplitAssignment(const std::string& item,
                                                    const std::string& option) {
  const size_t eq = item.find('=');
  if (eq == std::string::npos || eq == 0)
    throw std::invalid_argument(option + ": '" + item + "' is not NAME=VALUE");
  return {item.substr(0, eq), item.substr(eq + 1)};
}

}  // namespace

std::map<std::string, std::pair<double, double>> ParseBounds(const std::string& list) {
  std::map<std::string, std::pair<double, double>> out;
  if (list.empty()) return out;
  for (const std::string& item : SplitList(list)) {
    const auto [name, range] = SplitAssignment(item, "--bounds");
    if (out.count(name)) throw std::invalid_argument("--bounds gives " + name + " twice");
    const size_t colon = range.find(':');
    if (colon == std::string::npos)
      throw std::invalid_argument("--bounds: '" + item + "' is not NAME=LOW:HIGH");
    out[name] = {ParseNumber(range.substr(0, colon), "--bounds", item),
                 ParseNumber(range.substr(colon + 1), "--bounds", item)};
  }
  return out;
}

std::map<std::string, double> ParseValues(const std::string& list) {
  std::map<std::string, double> out;
  if (list.empty()) return out;
  for (const std::string& item : SplitList(list)) {
    const auto [name, value] = SplitAssignment(item, "--start");
    if (out.count(name)) throw std::invalid_argument("--start gives " + name + " twice");
    out[name] = ParseNumber(value, "--start", item);
  }
  return out;
}

void Progress(const std::string& what, size_t done, size_t total) {
  if (isatty(STDERR_FILENO))
    std::fprintf(stderr, "\r%s: %zu / %zu", what.c_str(), done, total);
  else if (done == total || done % (total / 4 + 1) == 0)
    std::fprintf(stderr, "%s: %zu / %zu\n", what.c_str(), done, total);
}

void ProgressDone() {
  if (isatty(STDERR_FILENO)) std::fprintf(stderr, "\n");
}

nlohmann::json FitToJson(const FitResult& fit, size_t trajectories) {
  nlohmann::json estimate = nlohmann::json::object(), fixed = nlohmann::json::object();
  for (size_t i = 0; i < fit.names.size(); ++i) {
    const bool is_estimated = std::find(fit.estimated.begin(), fit.estimated.end(),
                                        fit.names[i]) != fit.estimated.end();
    (is_estimated ? estimate : fixed)[fit.names[i]] = fit.estimate.params[i];
  }
  nlohmann::json interval = nlohmann::json::object();
  for (size_t k = 0; k < fit.estimate.intervals.size(); ++k)
    interval[fit.estimated[k]] = {fit.estimate.intervals[k].first, fit.estimate.intervals[k].second};
  nlohmann::json correlation = nlohmann::json::object();
  for (size_t a = 0; a < fit.estimate.correlation.size(); ++a)
    for (size_t b = 0; b < fit.estimate.correlation.size(); ++b) {
      const double c = fit.estimate.correlation[a][b];
      correlation[fit.estimated[a]][fit.estimated[b]] =
          std::isfinite(c) ? nlohmann::json(c) : nlohmann::json(nullptr);
    }
  nlohmann::json se = nlohmann::json::object(), se_sandwich = nlohmann::json::object();
  auto finite_or_null = [](double v) {
    return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr);
  };
  for (size_t k = 0; k < fit.estimate.standard_errors.size(); ++k) {
    se[fit.estimated[k]] = finite_or_null(fit.estimate.standard_errors[k]);
    se_sandwich[fit.estimated[k]] = finite_or_null(fit.estimate.sandwich_standard_errors[k]);
  }
  const EstimatorSummary& s = fit.estimate.summary;
  nlohmann::json trace = nlohmann::json::array();
  for (const TracePoint& p : s.trace) trace.push_back({p.evaluations, p.best_value});
  nlohmann::json out = {
      {"estimate", estimate},
      {"fixed", fixed},
      {"interval", interval},
      {"correlation", correlation},
      {"standard_error_hessian", se},
      {"standard_error_sandwich", se_sandwich},
      {"interval_method", fit.estimate.interval_method},
      {"profile_improvement", fit.profile_improvement},
      {"truth", fit.truth},
      {"log_likelihood", fit.estimate.log_likelihood},
      {"standard_error", fit.at_estimate.standard_error},
      {"marginalisation", fit.at_estimate.method()},
      {"evaluations", s.evaluations},
      {"iterations", s.iterations},
      {"wall_seconds", fit.total_seconds},
      {"setup_seconds", fit.setup_seconds},
      {"estimator_seconds", s.wall_seconds},
      {"uncertainty_seconds", fit.uncertainty_seconds},
      {"estimator", s.estimator},
      {"termination", ToString(s.termination)},
      {"message", s.message},
      {"seed", s.seed},
      {"trajectories", trajectories},
      {"trace", trace},
  };
  const BootstrapResult& b = fit.bootstrap;
  if (!b.intervals.empty()) {  // only when asked for: the default output is unchanged
    nlohmann::json bi = nlohmann::json::object(), bse = nlohmann::json::object();
    for (size_t k = 0; k < b.intervals.size(); ++k) {
      bi[fit.estimated[k]] = {b.intervals[k].first, b.intervals[k].second};
      bse[fit.estimated[k]] = finite_or_null(b.standard_errors[k]);
    }
    nlohmann::json bc = nlohmann::json::object();
    for (size_t a = 0; a < b.correlation.size(); ++a)
      for (size_t c = 0; c < b.correlation.size(); ++c)
        bc[fit.estimated[a]][fit.estimated[c]] = finite_or_null(b.correlation[a][c]);
    out["bootstrap_interval"] = bi;
    out["bootstrap_standard_errors"] = bse;
    out["bootstrap_correlation"] = bc;
    out["bootstrap"] = {{"replicates", b.replicates},
                        {"seed", b.seed},
                        {"engine_evaluations", b.engine_evaluations},
                        {"objective_evaluations", b.objective_evaluations},
                        {"budget_exhausted", b.budget_exhausted},
                        {"at_box_edge", b.at_box_edge},
                        {"full_data_gain", b.full_data_gain},
                        {"wall_seconds", b.wall_seconds},
                        {"method", b.method}};
  }
  return out;
}

std::vector<double> ParametersFromEstimateFile(const std::string& path,
                                               const std::vector<std::string>& names,
                                               const std::map<std::string, double>& truth) {
  if (std::filesystem::is_directory(path))
    throw std::runtime_error(path + ": is a folder, not an estimate file");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error(path + ": cannot open estimate file");
  std::ostringstream text;
  text << in.rdbuf();
  nlohmann::json j;
  try {
    j = ParseStrictJson(text.str());
  } catch (const std::invalid_argument& e) {
    throw std::runtime_error(path + ": malformed JSON: " + e.what());
  }
  if (!j.is_object() || !j.contains("estimate") || !j["estimate"].is_object())
    throw std::runtime_error(path + ": field 'estimate' is missing or not an object");
  const nlohmann::json& e = j["estimate"];
  for (const auto& [key, value] : e.items())
    if (std::find(names.begin(), names.end(), key) == names.end())
      throw std::runtime_error(path + ": field 'estimate." + Printable(key) +
                               "' is not a model parameter");
  std::vector<double> params;
  for (const std::string& name : names) {
    if (e.contains(name)) {
      if (!e[name].is_number() || !std::isfinite(e[name].get<double>()))
        throw std::runtime_error(path + ": field 'estimate." + name + "' is not a finite number");
      params.push_back(e[name].get<double>());
    } else if (truth.count(name)) {
      params.push_back(truth.at(name));
    } else {
      throw std::runtime_error(path + ": field 'estimate." + name +
                               "' is missing and the dataset records no truth for it");
    }
  }
  return params;
}

const CLI::Validator& Unsigned() {
  // Decimal digits that fit 64 bits: the conversion saturates (99999999999999999999
  // became 2^64 - 1, so two seeds gave one dataset) and reads hex.
  static const CLI::Validator check(
      [](const std::string& text) {
        if (text.find('-') != std::string::npos) return "'" + text + "' must be >= 0";
        uint64_t value = 0;
        const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
        if (text.empty() || ec != std::errc() || end != text.data() + text.size())
          return "'" + text + "' is not a decimal integer below 2^64";
        return std::string();
      },
      "");
  return check;
}

void RequireTrajectories(int trajectories) {
  if (trajectories < 1 || trajectories > kMaxTrajectories)
    throw std::invalid_argument("--trajectories = " + std::to_string(trajectories) +
                                "; must be in [1, " + std::to_string(kMaxTrajectories) + "]");
}

void RequireThreads(int threads) {
  if (threads < 0 || threads > kMaxThreads)
    throw std::invalid_argument("--threads = " + std::to_string(threads) + "; must be in [0, " +
                                std::to_string(kMaxThreads) + "] (0: every core)");
}

void RequireModelParameters(const AgentModel& model, const std::vector<double>& params,
                            const std::string& where) {
  try {
    model.observation->Bind(params);
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(where + ": " + e.what());
  }
}

void RequireDataOfModel(const Dataset& data, const AgentModel& model, const std::string& dir) {
  const std::string meta = dir + "/meta.json";
  const std::string expected = model.dynamics->name();
  if (data.info.dynamics != expected)
    throw std::invalid_argument(meta + ": field 'dynamics' is '" + data.info.dynamics +
                                "'; the likelihood recovers actions through '" + expected +
                                "' dynamics and cannot score it");
  const std::string space = model.observation->space().name();
  if (data.info.observation_space != space)
    throw std::invalid_argument(meta + ": field 'observation_space' is '" +
                                data.info.observation_space + "'; this command's model sees with '" +
                                space + "'");
  const std::string policy = model.policy->name();
  if (data.info.policy != policy)
    throw std::invalid_argument(meta + ": field 'policy' is '" + data.info.policy +
                                "'; this command's model acts with '" + policy + "'");
  // A misspelt name would otherwise be ignored, and its parameter taken as unknown.
  for (const auto& [name, value] : data.info.truth) {
    bool known = false;
    for (const ParameterSpec& s : model.observation->parameters()) known |= s.name == name;
    if (!known)
      throw std::invalid_argument(meta + ": field 'truth." + Printable(name) +
                                  "' is not a parameter of this command's model");
  }
  std::vector<double> truth;
  for (const ParameterSpec& s : model.observation->parameters()) {
    const auto t = data.info.truth.find(s.name);
    if (t == data.info.truth.end()) return;  // partial truths are checked where they are used
    truth.push_back(t->second);
  }
  RequireModelParameters(model, truth, meta + ": field 'truth'");
}

}  // namespace glimpse::cli
