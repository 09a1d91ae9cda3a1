#include "estimators/observation_fit.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <sstream>
#include <stdexcept>

namespace glimpse {

Objective LikelihoodObjective(const TrajectoryLikelihood& engine) {
  return [&engine](const std::vector<double>& params) {
    const LikelihoodResult r = engine.Evaluate(params);
    return ObjectiveValue{r.log_likelihood, r.standard_error};
  };
}

namespace {

// Half-widths, as fractions of the bounds, of the boxes the intervals are sought in,
// in turn (then the whole box).
constexpr double kUncertaintyWindows[] = {0.005, 0.05};
// The bootstrap's first step as a fraction of the bounds: its floor when the profile
// interval is a single point, and its value when there is no profile (Monte Carlo).
constexpr double kMinBootstrapStep = 1e-9;
constexpr double kFallbackBootstrapStep = 1e-3;

// Evaluates on an engine restricted to the estimator's latest focus box, rebuilt each
// time some coordinate's width has at least halved; points outside it go to the full
// engine. Both agree to rounding (TrajectoryLikelihood::Restricted), and the sequence
// of rebuilds is a function of the estimator's seed, so runs stay reproducible.
class FocusingObjective {
 public:
  explicit FocusingObjective(const TrajectoryLikelihood& full) : full_(full) {}

  ObjectiveValue operator()(const std::vector<double>& params) const {
    const TrajectoryLikelihood& engine = Inside(params) ? *focused_ : full_;
    const LikelihoodResult r = engine.Evaluate(params);
    return {r.log_likelihood, r.standard_error};
  }

  void Focus(const std::vector<double>& lower, const std::vector<double>& upper) {
    const TrajectoryLikelihood& current = focused_ ? *focused_ : full_;
    bool halved = false;
    for (size_t i = 0; i < lower.size(); ++i) {
      const double width = current.upper()[i] - current.lower()[i];
      if (width > 0.0 && upper[i] - lower[i] <= 0.5 * width) halved = true;
    }
    if (!halved) return;
    std::vector<double> lo = lower, hi = upper;
    for (size_t i = 0; i < lo.size(); ++i) {  // stay inside the full engine's box
      lo[i] = std::max(lo[i], full_.lower()[i]);
      hi[i] = std::min(hi[i], full_.upper()[i]);
    }
    // Restrict the focused engine further when the new box lies inside it (its cache
    // is already small), else start again from the full one.
    bool nested = focused_ != nullptr;
    for (size_t i = 0; nested && i < lo.size(); ++i)
      nested = lo[i] >= focused_->lower()[i] && hi[i] <= focused_->upper()[i];
    focused_ = std::make_unique<TrajectoryLikelihood>(
        nested ? focused_->Restricted(lo, hi) : full_.Restricted(lo, hi));
  }

 private:
  bool Inside(const std::vector<double>& p) const {
    if (!focused_) return false;
    for (size_t i = 0; i < p.size(); ++i)
      if (p[i] < focused_->lower()[i] || p[i] > focused_->upper()[i]) return false;
    return true;
  }

  const TrajectoryLikelihood& full_;
  std::unique_ptr<TrajectoryLikelihood> focused_;
};

}  // namespace

FitResult FitObservationModel(std::shared_ptr<const Dataset> data, const AgentModel& model,
                              const FitOptions& options) {
  const auto& specs = model.observation->parameters();
  FitResult fit;
  fit.truth = data->info.truth;
  for (const ParameterSpec& s : specs) fit.names.push_back(s.name);

  std::string why;
  if (options.bootstrap && !options.bootstrap_options.IsValid(&why))
    throw std::invalid_argument("bootstrap: " + why);  // before the costly part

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
  const auto is_estimated = [&](const std::string& name) {
    return std::find(options.parameters.begin(), options.parameters.end(), name) !=
           options.parameters.end();
  };
  for (const auto& [name, range] : options.bounds) {
    if (FindParameter(specs, name) < 0)
      throw std::invalid_argument("bounds given for unknown parameter '" + name + "'");
    // Refused, as a start is: the parameter is fixed at the truth, and bounds that did
    // not hold it would be silently ignored.
    if (!is_estimated(name))
      throw std::invalid_argument("bounds given for '" + name + "', which is not being estimated");
  }
  for (const auto& [name, value] : options.start)
    if (!is_estimated(name))
      throw std::invalid_argument("start given for '" + name + "', which is not being estimated");

  std::vector<size_t> bounded;  // estimated parameters whose bounds the user gave
  for (size_t i = 0; i < specs.size(); ++i) {
    const bool estimated =
        std::find(problem.estimated.begin(), problem.estimated.end(), static_cast<int>(i)) !=
        problem.estimated.end();
    auto b = options.bounds.find(specs[i].name);
    double lo = b != options.bounds.end() ? b->second.first : specs[i].lower;
    double hi = b != options.bounds.end() ? b->second.second : specs[i].upper;
    if (estimated) {
      if (!(std::isfinite(lo) && std::isfinite(hi) && lo < hi)) {
        std::ostringstream s;
        s << "bounds for " << specs[i].name << " are [" << lo << ", " << hi << "]; need lower < upper";
        throw std::invalid_argument(s.str());
      }
      problem.lower.push_back(lo);
      problem.upper.push_back(hi);
      const auto st = options.start.find(specs[i].name);
      const double start = st != options.start.end() ? st->second : 0.5 * (lo + hi);
      if (!(start >= lo && start <= hi)) {
        std::ostringstream s;
        s << "start " << specs[i].name << " = " << start << " is outside its bounds [" << lo
          << ", " << hi << "]";
        throw std::invalid_argument(s.str());
      }
      problem.start.push_back(start);
      if (b != options.bounds.end()) bounded.push_back(i);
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

  // The start and a user's bounds must lie where the model is defined: the estimator
  // would otherwise fail at the first point it draws there, naming the point and not
  // where it came from.
  try {
    model.observation->Bind(problem.start);
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(
        std::string("the start (the estimated parameters' starts, the others at the dataset's "
                    "truth) is outside the model: ") +
        e.what());
  }
  for (const size_t i : bounded) {
    for (const double edge : {problem.lower[i], problem.upper[i]}) {
      std::vector<double> p = problem.start;
      p[i] = edge;
      try {
        model.observation->Bind(p);
      } catch (const std::invalid_argument& e) {
        std::ostringstream s;
        s << "bounds for " << specs[i].name << " are [" << problem.lower[i] << ", "
          << problem.upper[i] << "], outside the model: " << e.what();
        throw std::invalid_argument(s.str());
      }
    }
  }

  using Clock = std::chrono::steady_clock;
  const auto seconds_since = [](Clock::time_point t) {
    return std::chrono::duration<double>(Clock::now() - t).count();
  };
  const auto t0 = Clock::now();
  const TrajectoryLikelihood engine(data, model, problem.lower, problem.upper,
                                    options.likelihood);
  fit.setup_seconds = seconds_since(t0);
  auto focusing = std::make_shared<FocusingObjective>(engine);
  problem.objective = [focusing](const std::vector<double>& p) { return (*focusing)(p); };
  problem.focus = [focusing](const std::vector<double>& lo, const std::vector<double>& hi) {
    focusing->Focus(lo, hi);
  };
  problem.likelihood = &engine;
  const auto estimator = MakeEstimator(options.estimator);
  fit.estimate = estimator->Estimate(problem, options.estimator_options);
  fit.at_estimate = engine.Evaluate(fit.estimate.params);
  // The profile intervals are also the bootstrap's step scale, so they are computed
  // for either; Monte Carlo has no exact profile.
  const bool intervals_wanted = options.uncertainty || options.bootstrap;
  const auto t_uncertainty = Clock::now();
  std::unique_ptr<TrajectoryLikelihood> local;
  Uncertainty u;
  if (intervals_wanted && !options.likelihood.force_monte_carlo) {
    // Intervals are far narrower than the box: work on engines restricted to
    // kUncertaintyWindows of the bounds around the estimate, each tried in turn while
    // an interval reaches the window's edge, and the full box last. Small windows make
    // the exact sweeps cheap (they update once per crossing inside the window).
    for (const double window : kUncertaintyWindows) {
      std::vector<double> lo = problem.lower, hi = problem.upper;
      for (int i : problem.estimated) {
        const double w = window * (problem.upper[i] - problem.lower[i]);
        lo[i] = std::max(problem.lower[i], fit.estimate.params[i] - w);
        hi[i] = std::min(problem.upper[i], fit.estimate.params[i] + w);
      }
      local = std::make_unique<TrajectoryLikelihood>(engine.Restricted(lo, hi));
      u = EstimateUncertainty(*local, fit.estimate.params, problem.estimated, lo, hi,
                              options.uncertainty_options);
      bool at_edge = false;
      for (size_t k = 0; k < problem.estimated.size(); ++k) {
        const int i = problem.estimated[k];
        at_edge = at_edge || (u.intervals[k].first <= lo[i] && lo[i] > problem.lower[i]) ||
                  (u.intervals[k].second >= hi[i] && hi[i] < problem.upper[i]);
      }
      if (!at_edge) break;
      local.reset();
    }
    if (!local) {
      u = EstimateUncertainty(engine, fit.estimate.params, problem.estimated, problem.lower,
                              problem.upper, options.uncertainty_options);
    }
    if (!u.improved_estimate.empty()) {
      // The estimator stopped short of the maximum, and the profiles went on to it.
      fit.estimate.params = u.improved_estimate;
      fit.at_estimate = engine.Evaluate(fit.estimate.params);
      fit.estimate.log_likelihood = fit.at_estimate.log_likelihood;
      fit.estimate.summary.final_value = fit.at_estimate.log_likelihood;
      fit.profile_improvement = u.improvement;
      std::ostringstream s;
      s << "; the profile intervals then found a point " << u.improvement
        << " nats higher, which is reported instead";
      fit.estimate.summary.message += s.str();
    }
    if (options.uncertainty) {
      fit.estimate.intervals = u.intervals;
      fit.estimate.correlation = u.correlation;
      fit.estimate.standard_errors = u.standard_errors;
      fit.estimate.sandwich_standard_errors = u.sandwich_standard_errors;
      fit.estimate.interval_method = u.method;
    }
  }
  fit.uncertainty_seconds = seconds_since(t_uncertainty);
  const auto t_bootstrap = Clock::now();
  if (options.bootstrap) {
    // First steps: half the profile interval (about two standard errors), or a small
    // fraction of the bounds where there is none.
    std::vector<double> steps;
    for (size_t k = 0; k < problem.estimated.size(); ++k) {
      const int i = problem.estimated[k];
      const double width = problem.upper[i] - problem.lower[i];
      const double half =
          k < u.intervals.size() ? 0.5 * (u.intervals[k].second - u.intervals[k].first) : 0.0;
      steps.push_back(k < u.intervals.size()
                          ? std::max(half, kMinBootstrapStep * width)
                          : kFallbackBootstrapStep * width);
    }
    fit.bootstrap = BootstrapIntervals(local ? *local : engine, fit.estimate.params,
                                       problem.estimated, problem.lower, problem.upper, steps,
                                       options.bootstrap_options);
  }
  fit.bootstrap_seconds = seconds_since(t_bootstrap);
  fit.total_seconds = seconds_since(t0);
  return fit;
}

}  // namespace glimpse
