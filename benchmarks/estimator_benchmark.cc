// The estimator benchmark: every estimator on every paper scenario and on a joint
// scenario, one Markdown table (error, 95% interval, evaluations, wall time) on
// stdout, and one convergence plot per scenario (best log-likelihood so far against
// evaluations, every estimator on it) as SVG in --plots.
//
//   build/benchmarks/estimator_benchmark --trajectories 500 --plots bench-plots
//
// paper-obs-* estimate (r_obs, theta_obs); paper-prob-* estimate p_obs; the joint
// scenario estimates all three. Everything is seeded: the same flags give the same
// table (up to wall time).
#include <CLI/CLI.hpp>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>

#include "estimators/observation_fit.h"
#include "inference/simulator.h"
#include "models/atomic_output.h"

namespace glimpse {
namespace {

struct Row {
  std::string scenario, estimator;
  FitResult fit;
};

std::string Svg(const std::string& title, const std::vector<Row>& rows) {
  constexpr double W = 640, H = 400, L = 70, R = 170, T = 30, B = 50;
  double max_e = 1, lo = INFINITY, hi = -INFINITY;
  for (const Row& r : rows)
    for (const TracePoint& p : r.fit.estimate.summary.trace) {
      if (!std::isfinite(p.best_value)) continue;
      max_e = std::max(max_e, static_cast<double>(p.evaluations));
      hi = std::max(hi, p.best_value);
    }
  // Show the last 1% of the climb, where estimators differ: from hi - 0.01 |hi| (or
  // the lowest value seen, if higher) to hi.
  for (const Row& r : rows)
    for (const TracePoint& p : r.fit.estimate.summary.trace)
      if (std::isfinite(p.best_value)) lo = std::min(lo, p.best_value);
  lo = std::max(lo, hi - 0.01 * std::abs(hi) - 1.0);
  const char* colours[] = {"#1b9e77", "#d95f02", "#7570b3", "#e7298a", "#66a61e", "#e6ab02", "#a6761d"};
  std::ostringstream s;
  s << "<svg xmlns='http://www.w3.org/2000/svg' width='" << W << "' height='" << H
    << "' font-family='sans-serif' font-size='12'>\n<rect width='100%' height='100%' fill='white'/>\n"
    << "<text x='" << L << "' y='18'>" << title << ": best log-likelihood so far</text>\n"
    << "<line x1='" << L << "' y1='" << H - B << "' x2='" << W - R << "' y2='" << H - B << "' stroke='black'/>\n"
    << "<line x1='" << L << "' y1='" << T << "' x2='" << L << "' y2='" << H - B << "' stroke='black'/>\n"
    << "<text x='" << (L + W - R) / 2 << "' y='" << H - 15 << "' text-anchor='middle'>objective evaluations (log scale)</text>\n";
  auto X = [&](double e) { return L + (W - L - R) * std::log10(std::max(1.0, e)) / std::log10(max_e + 1); };
  auto Y = [&](double v) { return H - B - (H - T - B) * (std::clamp(v, lo, hi) - lo) / std::max(hi - lo, 1e-9); };
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.6g", hi);
  s << "<text x='" << L - 5 << "' y='" << T + 4 << "' text-anchor='end'>" << buf << "</text>\n";
  std::snprintf(buf, sizeof buf, "%.6g", lo);
  s << "<text x='" << L - 5 << "' y='" << H - B << "' text-anchor='end'>" << buf << "</text>\n";
  for (size_t k = 0; k < rows.size(); ++k) {
    const char* c = colours[k % 7];
    s << "<polyline fill='none' stroke='" << c << "' stroke-width='2' points='";
    for (const TracePoint& p : rows[k].fit.estimate.summary.trace)
      if (std::isfinite(p.best_value)) s << X(p.evaluations) << "," << Y(p.best_value) << " ";
    s << "'/>\n<text x='" << W - R + 10 << "' y='" << T + 16 * (k + 1) << "' fill='" << c << "'>"
      << rows[k].estimator << "</text>\n";
  }
  s << "</svg>\n";
  return s.str();
}

}  // namespace
}  // namespace glimpse

int main(int argc, char** argv) {
  using namespace glimpse;
  CLI::App app{"Every estimator on every paper scenario and a joint one"};
  int trajectories = 500, threads = 0;
  uint64_t seed = 1;
  std::string plots = "estimator-benchmark-plots", only_scenario, only_estimator;
  app.add_option("--trajectories", trajectories, "trajectories per scenario (default 500)");
  app.add_option("--seed", seed, "simulation and estimator seed (default 1)");
  app.add_option("--threads", threads, "threads (default: all)");
  app.add_option("--plots", plots, "folder for the convergence plots (SVG)");
  app.add_option("--scenario", only_scenario, "run only this scenario");
  app.add_option("--estimator", only_estimator, "run only this estimator");
  bool force = false;
  app.add_flag("--force", force, "replace convergence plots already in --plots");
  CLI11_PARSE(app, argc, argv);

  struct Case {
    std::string name;
    Scenario scenario;
    std::vector<std::string> params;
  };
  std::vector<Case> cases;
  for (const std::string& n : KnownScenarios()) {
    if (n == "paper-policy") continue;
    cases.push_back({n, MakeScenario(n),
                     n.rfind("paper-obs", 0) == 0 ? std::vector<std::string>{"r_obs", "theta_obs"}
                                                  : std::vector<std::string>{"p_obs"}});
  }
  Scenario joint = PaperScenario(63.0, 0.61, 0.7);
  joint.name = "joint-63-0.61-0.7";
  cases.push_back({joint.name, joint, {"r_obs", "theta_obs", "p_obs"}});
  const std::vector<std::string> estimators = {"cem", "bo", "profile", "ceres",
                                               "cem+profile", "cem+ceres", "bo+ceres"};
  try {
    std::filesystem::create_directories(plots);
    // Refused before the work, not after hours of it: a narrower run (one estimator)
    // would replace a whole run's plots.
    for (const Case& c : cases)
      if ((only_scenario.empty() || c.name == only_scenario) &&
          std::filesystem::exists(plots + "/" + c.name + ".svg") && !force)
        throw std::runtime_error(plots + "/" + c.name +
                                 ".svg: already exists; pass --force to replace it");
    std::printf("| scenario | estimator | parameter | truth | estimate | error | 95%% interval | evaluations | wall s |\n");
    std::printf("|---|---|---|---|---|---|---|---|---|\n");
    for (Case& c : cases) {
      if (!only_scenario.empty() && c.name != only_scenario) continue;
      c.scenario.trajectories = trajectories;
      SimulationOptions sim;
      sim.seed = seed;
      sim.threads = threads;
      auto data = std::make_shared<const Dataset>(SimulateScenario(c.scenario, PaperAgentModel(), sim));
      std::vector<Row> rows;
      for (const std::string& e : estimators) {
        if (!only_estimator.empty() && e != only_estimator) continue;
        FitOptions o;
        o.estimator = e;
        o.parameters = c.params;
        o.estimator_options.seed = seed;
        o.likelihood.threads = threads;
        Row row{c.name, e, FitObservationModel(data, PaperAgentModel(), o)};
        const FitResult& f = row.fit;
        for (size_t k = 0; k < f.estimated.size(); ++k) {
          const int i = FindParameter(PaperAgentModel().observation->parameters(), f.estimated[k]);
          const double truth = f.truth.at(f.estimated[k]), est = f.estimate.params[i];
          const bool p = f.estimated[k] == "p_obs";
          std::printf("| %s | %s | %s | %.6g | %.7g | %s%.4f%s | [%.7g, %.7g] | %d | %.2f |\n",
                      c.name.c_str(), e.c_str(), f.estimated[k].c_str(), truth, est,
                      est - truth >= 0 ? "+" : "", p ? est - truth : 100.0 * (est - truth) / truth,
                      p ? "" : "%", f.estimate.intervals[k].first, f.estimate.intervals[k].second,
                      f.estimate.summary.evaluations, f.estimate.summary.wall_seconds);
        }
        std::fflush(stdout);
        rows.push_back(std::move(row));
      }
      WriteFileAtomically(plots + "/" + c.name + ".svg", Svg(c.name, rows), force,
                          [](const std::string& path) { return FileStartsWith(path, "<svg"); });
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "estimator_benchmark: error: %s\n", e.what());
    return 1;
  }
  std::printf("\nErrors: relative for r_obs and theta_obs, absolute for p_obs.\n");
  return 0;
}
