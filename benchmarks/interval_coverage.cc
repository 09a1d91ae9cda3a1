// How often the 95% intervals cover the truth: seeded datasets of one scenario, each
// fitted from the middle of the bounds (the exact `profile` estimator) with the
// profile intervals cut at the change-point limit for thresholds (the default,
// estimators/uncertainty.h) and at Wilks's 1.92 nats for every parameter, and, with
// --bootstrap N, the bootstrap's percentile intervals. One Markdown table on stdout:
// per parameter and kind of interval, the datasets covered, the median width; the
// spread of the estimates against the median standard error reported; and the
// estimates' correlations across the datasets.
//
//   build/benchmarks/interval_coverage --trajectories 50 --datasets 60
//
// The defaults are paper-prob-2 (its cone, p_obs 0.4) with generation noise on the
// actions (sigma_v 0.3, sigma_omega 0.03), so that the likelihood is a staircase of
// many small steps, the regime in which Wilks's cut is farthest from right.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "estimators/observation_fit.h"
#include "inference/simulator.h"
#include "models/agent_model.h"

namespace glimpse {
namespace {

struct Tally {
  int covered = 0, fits = 0;
  std::vector<double> widths;
};

double Median(std::vector<double> v) {
  if (v.empty()) return std::nan("");
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

}  // namespace
}  // namespace glimpse

int main(int argc, char** argv) {
  using namespace glimpse;
  CLI::App app{"Coverage of the 95% intervals over seeded datasets"};
  int trajectories = 50, datasets = 60, threads = 0, bootstrap = 0;
  uint64_t seed = 101;
  std::string scenario_name = "paper-prob-2";
  double sigma_v = 0.3, sigma_omega = 0.03;
  app.add_option("--trajectories", trajectories, "trajectories per dataset (default 50)")
      ->check(CLI::PositiveNumber);
  app.add_option("--datasets", datasets, "seeded datasets (default 60)")->check(CLI::PositiveNumber);
  app.add_option("--seed", seed, "seed of the first dataset; then seed + 1, ... (default 101)");
  app.add_option("--scenario", scenario_name, "named scenario: its world and truth (default paper-prob-2)");
  app.add_option("--sigma-v", sigma_v, "generation noise on v (default 0.3)")->check(CLI::NonNegativeNumber);
  app.add_option("--sigma-omega", sigma_omega, "generation noise on omega (default 0.03)")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--bootstrap", bootstrap, "also bootstrap intervals from this many replicates (default 0: none)")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--threads", threads, "threads (default: all)")->check(CLI::NonNegativeNumber);
  CLI11_PARSE(app, argc, argv);
  if (bootstrap == 1) {
    std::fprintf(stderr, "interval_coverage: --bootstrap needs at least 2 replicates\n");
    return 2;
  }

  try {
    const AgentModel model = PaperAgentModel();
    Scenario scenario = MakeScenario(scenario_name);
    scenario.trajectories = trajectories;
    scenario.noise.sigma = {sigma_v, sigma_omega, 0.0};
    const std::vector<std::string> names = {"r_obs", "theta_obs", "p_obs"};
    const std::vector<std::string> kinds = {"profile, change-point cut for thresholds",
                                            "profile, Wilks's cut for all", "bootstrap percentile"};
    std::map<std::string, Tally> tallies;  // kind + name
    std::map<std::string, std::vector<double>> deviations, errors;
    for (int d = 0; d < datasets; ++d) {
      SimulationOptions sim;
      sim.seed = seed + static_cast<uint64_t>(d);
      sim.threads = threads;
      const auto data = std::make_shared<const Dataset>(SimulateScenario(scenario, model, sim));
      for (int kind = 0; kind < 2; ++kind) {
        FitOptions o;
        o.estimator = "profile";
        o.parameters = names;
        o.likelihood.threads = threads;
        o.uncertainty_options.wilks_for_thresholds = kind == 1;
        o.bootstrap = kind == 0 && bootstrap > 0;
        o.bootstrap_options.replicates = std::max(bootstrap, 2);
        const FitResult fit = FitObservationModel(data, model, o);
        for (size_t k = 0; k < names.size(); ++k) {
          const double truth = fit.truth.at(names[k]);
          const auto add = [&](const std::string& which, std::pair<double, double> interval) {
            Tally& t = tallies[which + names[k]];
            ++t.fits;
            t.covered += interval.first <= truth && truth <= interval.second;
            t.widths.push_back(interval.second - interval.first);
          };
          add(kinds[kind], fit.estimate.intervals[k]);
          if (kind == 0 && o.bootstrap) add(kinds[2], fit.bootstrap.intervals[k]);
          if (kind == 0) {
            deviations[names[k]].push_back(fit.estimate.params[k] - truth);
            errors[names[k]].push_back(fit.estimate.standard_errors[k]);
          }
        }
      }
      std::fprintf(stderr, "interval_coverage: %d / %d datasets\n", d + 1, datasets);
    }
    std::printf("%s: %d datasets of %d trajectories (seeds %llu to %llu), generation noise "
                "(sigma_v %g, sigma_omega %g)\n\n",
                scenario_name.c_str(), datasets, trajectories, static_cast<unsigned long long>(seed),
                static_cast<unsigned long long>(seed) + datasets - 1, sigma_v, sigma_omega);
    std::printf("| parameter | interval | covered | coverage | median width |\n|---|---|---|---|---|\n");
    for (const std::string& n : names)
      for (const std::string& kind : kinds) {
        const auto t = tallies.find(kind + n);
        if (t == tallies.end()) continue;
        std::printf("| %s | %s | %d / %d | %.3f | %.4g |\n", n.c_str(), kind.c_str(),
                    t->second.covered, t->second.fits,
                    static_cast<double>(t->second.covered) / t->second.fits, Median(t->second.widths));
      }
    std::printf("\n| parameter | sd of the estimates | robust sd (1.4826 MAD) | median standard error |\n|---|---|---|---|\n");
    for (const std::string& n : names) {
      const std::vector<double>& x = deviations[n];
      double mean = 0.0, ss = 0.0;
      for (double v : x) mean += v / static_cast<double>(x.size());
      for (double v : x) ss += (v - mean) * (v - mean);
      std::vector<double> abs_dev;
      const double median = Median(x);
      for (double v : x) abs_dev.push_back(std::abs(v - median));
      std::vector<double> finite;
      for (double e : errors[n])
        if (std::isfinite(e)) finite.push_back(e);
      char se[32] = "none (threshold)";
      if (!finite.empty()) std::snprintf(se, sizeof se, "%.4g", Median(finite));
      std::printf("| %s | %.4g | %.4g | %s |\n", n.c_str(),
                  x.size() > 1 ? std::sqrt(ss / static_cast<double>(x.size() - 1)) : std::nan(""),
                  1.4826 * Median(abs_dev), se);
    }
    std::printf("\n| correlation of the estimates | r_obs, theta_obs | r_obs, p_obs | theta_obs, p_obs |\n|---|---|---|---|\n|  across the datasets |");
    for (const auto& [a, b] : {std::pair{0, 1}, std::pair{0, 2}, std::pair{1, 2}}) {
      const std::vector<double>& x = deviations[names[a]];
      const std::vector<double>& y = deviations[names[b]];
      double mx = 0.0, my = 0.0, sxy = 0.0, sxx = 0.0, syy = 0.0;
      for (size_t i = 0; i < x.size(); ++i) mx += x[i] / x.size(), my += y[i] / y.size();
      for (size_t i = 0; i < x.size(); ++i) {
        sxy += (x[i] - mx) * (y[i] - my);
        sxx += (x[i] - mx) * (x[i] - mx);
        syy += (y[i] - my) * (y[i] - my);
      }
      std::printf(" %.3f |", sxy / std::sqrt(sxx * syy));
    }
    std::printf("\n");
  } catch (const std::exception& e) {
    std::fprintf(stderr, "interval_coverage: %s\n", e.what());
    return 1;
  }
  return 0;
}
