#include "estimators/observation_fit.h"

#include <algorithm>
#include <chrono>
#include <sstream>
#include <stdexcept>

namespace glimpse {

Objective LikelihoodObjective(const TrajectoryLikelihood& engine) {
  return [&engine](const std::vector<double>& params) {
    const LikelihoodResult r = engine.Evaluate(params);
    return ObjectiveValue{r.log_likelihood, r.standard_error};
  };
}

FitResult FitObservationModel(std::shared_ptr<const Dataset> data, const AgentModel& model,
                              const FitOptions& options) {
  const auto& specs = model.observation->parameters();
  FitResult fit;
  fit.truth = data->info.truth;
  for (const ParameterSpec& s : specs) fit.names.push_back(s.name);

  EstimationProblem problem;
  problem.names = fit.names;
  for (const std::string& name : options.parameters) {
    const int i = FindParameter(specs, name);
    if (i < 0) {
      std::string known;
      for (const auto& n : fit.names) known += (known.empty() ? "" : ", ") + n;
      throw std::invalid_argument("unknown parameter '" + name + "'; the model has " + known);
    }
    problem.estimated.push_back(i);
    fit.estimated.push_back(name);
  }
  for (const auto& [name, range] : options.bounds)
    if (FindParameter(specs, name) < 0)
      throw std::invalid_argument("bounds given for unknown parameter '" + name + "'");

  for (size_t i = 0; i < specs.size(); ++i) {
    const bool estimated =
        std::find(problem.estimated.begin(), problem.estimated.end(), static_cast<int>(i)) !=
        problem.estimated.end();
    auto b = options.bounds.find(specs[i].name);
    double lo = b != options.bounds.end() ? b->second.first : specs[i].lower;
    double hi = b != options.bounds.end() ? b->second.second : specs[i].upper;
    if (estimated) {
      if (!(lo < hi)) {
        std::ostringstream s;
        s << "bounds for " << specs[i].name << " are [" << lo << ", " << hi << "]; need lower < upper";
        throw std::invalid_argument(s.str());
      }
      problem.lower.push_back(lo);
      problem.upper.push_back(hi);
      problem.start.push_back(0.5 * (lo + hi));
    } else {
      const auto t = fit.truth.find(specs[i].name);
      if (t == fit.truth.end())
        throw std::invalid_argument("the dataset records no truth for " + specs[i].name +
                                    ", which is not being estimated; estimate it too");
      problem.lower.push_back(t->second);
      problem.upper.push_back(t->second);
      problem.start.push_back(t->second);
    }
  }

  const auto t0 = std::chrono::steady_clock::now();
  const TrajectoryLikelihood engine(data, model, problem.lower, problem.upper,
                                    options.likelihood);
  fit.setup_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  problem.objective = LikelihoodObjective(engine);
  const auto estimator = MakeEstimator(options.estimator);
  fit.estimate = estimator->Estimate(problem, options.estimator_options);
  fit.at_estimate = engine.Evaluate(fit.estimate.params);
  return fit;
}

}  // namespace glimpse
