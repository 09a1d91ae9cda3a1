// How to add your own observation model, without touching inference/ or estimators/.
//
// The model: a cone whose detection probability falls with distance. Inside the cone
// of range r_obs and half-angle theta_obs, an obstacle at distance d is noticed with
// probability p_obs * exp(-d / decay); outside, never. We
//   1. define it (an ObservationSpace: parameters, a conservative candidate test, and
//      a membership weight), and check it keeps the promises the engine relies on
//      (CheckObservationSpace),
//   2. simulate a dataset with it through the public simulator,
//   3. estimate r_obs, theta_obs and decay with CEM through the public fitting API,
// and print truth against estimate. It exits with 1 if the check finds a problem or
// r_obs or theta_obs is off by more than 1%, so the test suite runs it as a check
// that the recipe works.
//
//   build/examples/custom_observation_model [trajectories]
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>

#include "estimators/observation_fit.h"
#include "examples/example_arguments.h"
#include "inference/simulator.h"
#include "models/attractor_repulsor_policy.h"
#include "models/cone_observation_space.h"
#include "models/observation_space_check.h"
#include "models/unicycle.h"

namespace {

using glimpse::SensedObstacle;

// Step 1: the model.
class FadingCone final : public glimpse::ObservationSpace {
 public:
  std::vector<glimpse::ParameterSpec> parameters() const override {
    // r_obs and theta_obs move the edge of the weight's support: the likelihood is a
    // staircase along them, which their intervals and standard errors must know.
    return {{"r_obs", 10.0, 125.0, "range, world units", glimpse::ParameterKind::kThreshold},
            {"theta_obs", 0.1, 1.25, "half-angle, radians", glimpse::ParameterKind::kThreshold},
            {"decay", 10.0, 400.0, "distance over which detection falls by e"}};
  }

  // Only the cone limits the support; decay never makes the weight zero.
  bool MayIntersect(const SensedObstacle& o, std::span<const double> /*lower*/,
                    std::span<const double> upper) const override {
    return glimpse::ConeContainsDisc(o, upper[0], std::cos(upper[1]), std::sin(upper[1]));
  }

  // Optional: no disc farther than the widest range is ever inside, which lets the
  // engine skip far obstacles when it caches a dataset.
  double Reach(std::span<const double> upper) const override { return upper[0]; }

  std::unique_ptr<glimpse::Membership> Bind(std::span<const double> p) const override {
    if (!(p[0] > 0 && p[1] > 0 && p[1] <= glimpse::kPi && p[2] > 0))
      throw std::invalid_argument("fading cone: r_obs, theta_obs in (0, pi], decay must be > 0");
    return std::make_unique<FadingWeight>(p[0], p[1], p[2]);
  }

  std::string name() const override { return "fading-cone"; }

 private:
  class FadingWeight final : public glimpse::Membership {
   public:
    FadingWeight(double r, double theta, double decay)
        : r_(r), c_(std::cos(theta)), s_(std::sin(theta)), decay_(decay) {}
    double Weight(const SensedObstacle& o) const override {
      if (!glimpse::ConeContainsDisc(o, r_, c_, s_)) return 0.0;
      return std::exp(-static_cast<double>(o.distance) / decay_);
    }

   private:
    double r_, c_, s_, decay_;
  };
};

}  // namespace

int main(int argc, char** argv) {
  const int trajectories = glimpse::examples::TrajectoriesArgument(argc, argv, 100);

  // Step 1, continued: a sampling check of the promises (a conservative MayIntersect,
  // weights in [0, 1], ...). A broken one would silently bias the likelihood.
  const auto problems = glimpse::CheckObservationSpace(FadingCone());
  for (const std::string& p : problems) std::fprintf(stderr, "fading-cone: %s\n", p.c_str());
  if (!problems.empty()) return 1;

  // The agent: the paper's unicycle and policy, with our observation model.
  glimpse::AgentModel model;
  model.dynamics = std::make_shared<glimpse::Unicycle>();
  model.observation =
      std::make_shared<glimpse::ObservationModel>(std::make_shared<FadingCone>());
  model.policy = std::make_shared<glimpse::AttractorRepulsorPolicy>();

  // Step 2: simulate. The truth is keyed by the model's own parameter names.
  glimpse::Scenario scenario = glimpse::PaperScenario(60.0, 0.5, 0.9);
  scenario.name = "fading-cone-demo";
  scenario.truth["decay"] = 80.0;
  scenario.trajectories = trajectories;
  glimpse::SimulationOptions sim;
  sim.seed = 11;
  auto data = std::make_shared<const glimpse::Dataset>(
      glimpse::SimulateScenario(scenario, model, sim));

  // Step 3: estimate the cone and the decay; p_obs stays at its recorded truth.
  glimpse::FitOptions fit_options;
  fit_options.parameters = {"r_obs", "theta_obs", "decay"};
  fit_options.estimator_options.seed = 5;
  const glimpse::FitResult fit = glimpse::FitObservationModel(data, model, fit_options);

  // Every fit carries 95% intervals; the smooth decay also gets a standard error from
  // the likelihood's curvature, the cone's thresholds none (their likelihood is a
  // staircase: estimators/uncertainty.h).
  std::printf("%-10s %10s %12s %9s   %-26s %s\n", "parameter", "truth", "estimate", "error",
              "95% interval", "std. error");
  for (size_t i = 0; i < fit.names.size(); ++i) {
    const double truth = fit.truth.at(fit.names[i]), e = fit.estimate.params[i];
    const auto k = std::find(fit.estimated.begin(), fit.estimated.end(), fit.names[i]) -
                   fit.estimated.begin();
    char interval[64] = "(fixed)", se[32] = "-";
    if (k < static_cast<long>(fit.estimate.intervals.size())) {
      std::snprintf(interval, sizeof interval, "[%.6g, %.6g]", fit.estimate.intervals[k].first,
                    fit.estimate.intervals[k].second);
      if (std::isfinite(fit.estimate.standard_errors[k]))
        std::snprintf(se, sizeof se, "%.3g", fit.estimate.standard_errors[k]);
    }
    std::printf("%-10s %10.4f %12.4f %+8.3f%%   %-26s %s\n", fit.names[i].c_str(), truth, e,
                100.0 * (e - truth) / truth, interval, se);
  }
  std::printf("%s\n%s\n", fit.estimate.summary.BriefReport().c_str(),
              fit.estimate.interval_method.c_str());
  for (int i : {0, 1})
    if (std::abs(fit.estimate.params[i] / fit.truth.at(fit.names[i]) - 1.0) > 0.01) return 1;
  return 0;
}
