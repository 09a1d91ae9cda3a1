// How precise must an imitation of the reference policy be for a given Fréchet mean?
//
// The roll-out metric compares a learned policy with the deterministic reference on
// the same layout, and the reference's path is chaotic: where an obstacle sits at the
// edge of the cone, a small offset decides whether it is noticed, and the two paths
// part around it. This program measures that amplification with the policy taken out:
// a "perturbed reference" plans like the learned policy (every `stride` steps, from
// what it noticed at the decision step, carried out by ExecuteDisplacement as a
// roll-out carries out a plan), but its plan is the reference's own next `stride`
// steps, plus independent normal errors of `sigma` on each of dx, dy and
// `psi_ratio * sigma` on dpsi. The table gives, per sigma, the normalised Fréchet
// distance to the reference (mean, median) and the goal rate.
//
// With --model it also measures a trained policy's per-decision error where that
// curve needs it: at states along the reference's own path (every --every steps of
// --model-layouts layouts), the first planned displacement, over --draws diffusion
// draws, against the reference's next stride steps, split into bias (the draws'
// mean) and spread (about that mean). Its root-mean-square error per component
// places it on the curve. It measures error along the reference's path only, where
// the learned policy's own errors have not yet taken it elsewhere.
//
//   build/benchmarks/imitation_error_budget --layouts 100 --repeats 5
//   build/benchmarks/imitation_error_budget --model policy.gdp --samples 5 --model-only
#include <CLI/CLI.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <utility>
#include <vector>

#include "inference/frechet_distance.h"
#include "inference/mean_and_std.h"
#include "inference/policy_rollout.h"
#include "inference/random_stream.h"
#include "inference/simulator.h"
#include "models/agent_model.h"
#include "models/diffusion/diffusion_policy.h"
#include "models/scenario.h"

namespace glimpse {
namespace {

struct Setting {
  Setting(Scenario s, uint64_t layout_seed)
      : scenario(std::move(s)),
        params(ParametersFromMap(model, scenario.truth)),
        detection(model.observation->Bind(params)),
        spec{scenario.h, scenario.max_steps, {}},
        seed(layout_seed) {}

  Scenario scenario;
  AgentModel model = PaperAgentModel();
  std::vector<double> params;
  std::unique_ptr<DetectionFunction> detection;
  TrajectorySpec spec;
  uint64_t seed;
};

// The reference's next `stride` steps from `from` at step t, noticing what it noticed
// at t throughout (the information a plan made at t has).
AgentState NextStrideHeld(const Setting& s, const World& world, const AgentState& from, int t,
                          int stride, const RandomStream& detection_draws, uint32_t layout) {
  std::vector<DetectedObstacle> noticed;
  NoticeObstacles(world, *s.detection, detection_draws, layout, t, t * s.spec.h, from, noticed);
  AgentState x = from;
  for (int k = 0; k < stride; ++k) {
    const PolicyContext context{world.goal, (t + k) * s.spec.h};
    x = s.model.dynamics->Step(x, s.model.policy->Act(x, context, noticed), s.spec.h);
  }
  return x;
}

std::vector<AgentState> PerturbedReference(const Setting& s, const World& world, uint32_t layout,
                                           int stride, double sigma, double psi_ratio,
                                           const RandomStream& errors, uint32_t repeat) {
  const RandomStream detection_draws(s.seed, RandomStream::Purpose::kDetection);
  std::vector<AgentState> states{world.start};
  int t = 0;
  for (uint32_t decision = 0; t < s.spec.max_steps; ++decision) {
    const AgentState from = states.back();
    const AgentState to = NextStrideHeld(s, world, from, t, stride, detection_draws, layout);
    const auto z = errors.Normals(layout, decision, repeat);
    // Float, as a network's plan is.
    const Vec2 d(static_cast<float>(to.position.x() - from.position.x() + sigma * z[0]),
                 static_cast<float>(to.position.y() - from.position.y() + sigma * z[1]));
    const double dpsi = static_cast<float>(WrapAngle(to.psi - from.psi) + psi_ratio * sigma * z[2]);
    if (ExecuteDisplacement(world, d, dpsi, stride, true, s.spec.max_steps, t, states)) break;
  }
  return states;
}

// Layouts 0 .. count - 1 of the setting's seed and the reference's path on each.
struct ReferencePaths {
  std::vector<World> worlds;
  std::vector<std::vector<AgentState>> paths;
};

ReferencePaths DrawReferencePaths(const Setting& s, int count) {
  ReferencePaths out;
  for (int i = 0; i < count; ++i) {
    out.worlds.push_back(DrawLayout(s.scenario, s.seed, static_cast<uint32_t>(i)));
    out.paths.push_back(SimulateTrajectory(out.worlds.back(), s.model, s.params, s.spec, s.seed,
                                           static_cast<uint32_t>(i)));
  }
  return out;
}

double Frechet(const World& world, const std::vector<AgentState>& a,
               const std::vector<AgentState>& b) {
  std::vector<Vec2> pa, pb;
  for (const AgentState& x : a) pa.push_back(x.position);
  for (const AgentState& x : b) pb.push_back(x.position);
  return NormalizedFrechet(pa, pb, world.start.position, world.goal);
}

void PrintBudget(const Setting& s, int layouts, int repeats, int stride, double psi_ratio,
                 const std::vector<double>& sigmas) {
  const auto [worlds, reference] = DrawReferencePaths(s, layouts);
  std::printf("Perturbed reference at (r_obs %.4g, theta_obs %.4g, p_obs %.4g), %d layouts "
              "(seed %llu) x %d repeats, stride %d, dpsi error %.3g x sigma:\n\n",
              s.scenario.truth.at("r_obs"), s.scenario.truth.at("theta_obs"),
              s.scenario.truth.at("p_obs"), layouts, static_cast<unsigned long long>(s.seed),
              repeats, stride, psi_ratio);
  std::printf("| sigma (dx, dy) | Fréchet mean | median | goal rate |\n|---|---|---|---|\n");
  const RandomStream errors(s.seed, RandomStream::Purpose::kPolicy);
  for (const double sigma : sigmas) {
    std::vector<double> f(static_cast<size_t>(layouts) * repeats);
    std::vector<char> goal(f.size());
#pragma omp parallel for schedule(dynamic)
    for (int k = 0; k < static_cast<int>(f.size()); ++k) {
      const int i = k % layouts;
      const auto repeat = static_cast<uint32_t>(k / layouts);
      const std::vector<AgentState> x = PerturbedReference(
          s, worlds[i], static_cast<uint32_t>(i), stride, sigma, psi_ratio, errors, repeat);
      f[k] = Frechet(worlds[i], x, reference[i]);
      goal[k] = worlds[i].GoalReached(x.back().position);
    }
    const double mean = MeanAndStd(f).first;
    std::vector<double> sorted = f;
    std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
    const double reached = static_cast<double>(std::count(goal.begin(), goal.end(), 1));
    std::printf("| %.3g | %.2f | %.2f | %.3f |\n", sigma, mean,
                sorted[sorted.size() / 2], reached / f.size());
  }
}

void PrintModelError(const Setting& s, const std::string& path, int samples, int layouts,
                     int every, int draws) {
  const DiffusionPolicy policy(ReadDiffusionModel(path), "", 1, 1.0, samples);
  const int stride = policy.model().policy.action_stride;
  const int frames = policy.model().observation.observation_steps;
  const RandomStream detection_draws(s.seed, RandomStream::Purpose::kDetection);
  const RandomStream noise(s.seed + 1, RandomStream::Purpose::kPolicy);
  struct Point {
    int layout, t;
  };
  const auto [worlds, reference] = DrawReferencePaths(s, layouts);
  std::vector<Point> points;
  for (int i = 0; i < layouts; ++i) {
    const int last = static_cast<int>(reference[i].size()) - 1;
    for (int t = stride * (frames - 1); t + stride <= last; t += every) points.push_back({i, t});
  }
  // Per point: squared bias and mean squared spread, of (dx, dy) summed and of dpsi.
  std::vector<double> bias_xy(points.size()), spread_xy(points.size()), bias_psi(points.size()),
      spread_psi(points.size());
#pragma omp parallel
  {
    DiffusionPolicy worker(policy);
    std::vector<float> normals(worker.NormalsPerDecision()), actions(worker.ActionsSize());
#pragma omp for schedule(dynamic)
    for (int p = 0; p < static_cast<int>(points.size()); ++p) {
      const auto [i, t] = points[p];
      const std::vector<AgentState>& ref = reference[i];
      std::vector<ObservationFrame> history(frames);
      for (int k = 0; k < frames; ++k) {
        const int at = t - stride * (frames - 1 - k);
        history[k].state = ref[at];
        history[k].goal = worlds[i].goal;
        NoticeObstacles(worlds[i], *s.detection, detection_draws, static_cast<uint32_t>(i), at,
                        at * s.spec.h, ref[at], history[k].detected);
      }
      const Vec2 truth = ref[t + stride].position - ref[t].position;
      const double truth_psi = WrapAngle(ref[t + stride].psi - ref[t].psi);
      std::vector<Vec2> d(draws);
      std::vector<double> dpsi(draws);
      for (int r = 0; r < draws; ++r) {
        for (size_t j = 0; j < normals.size(); j += 4) {
          const auto z = noise.Normals(static_cast<uint32_t>(p), static_cast<uint32_t>(r),
                                       static_cast<uint32_t>(j / 4));
          for (size_t q = 0; q < 4 && j + q < normals.size(); ++q)
            normals[j + q] = static_cast<float>(z[q]);
        }
        worker.Plan(history, normals, actions);
        d[r] = Vec2(actions[0], actions[1]);
        dpsi[r] = actions[2];
      }
      Vec2 mean = Vec2::Zero();
      double mean_psi = 0.0;
      for (int r = 0; r < draws; ++r) mean += d[r] / draws, mean_psi += dpsi[r] / draws;
      bias_xy[p] = (mean - truth).squaredNorm();
      bias_psi[p] = std::pow(mean_psi - truth_psi, 2);
      for (int r = 0; r < draws; ++r) {
        spread_xy[p] += (d[r] - mean).squaredNorm() / (draws - 1);
        spread_psi[p] += std::pow(dpsi[r] - mean_psi, 2) / (draws - 1);
      }
    }
  }
  auto rms = [&](const std::vector<double>& v, double per) {
    return std::sqrt(MeanAndStd(v).first / per);
  };
  const double b = rms(bias_xy, 2), sp = rms(spread_xy, 2);
  const std::string consensus =
      samples > 1 ? std::string(" (") + ConsensusName(policy.consensus()) + ")" : "";
  std::printf("\n%s, %d sample(s) a decision%s, %zu decisions along the reference's path "
              "(%d layouts, every %d steps, %d draws each):\n\n",
              path.c_str(), samples, consensus.c_str(), points.size(), layouts, every, draws);
  std::printf("| per component | bias | spread | root mean square |\n|---|---|---|---|\n");
  std::printf("| dx, dy | %.4f | %.4f | %.4f |\n", b, sp, std::hypot(b, sp));
  const double bp = rms(bias_psi, 1), spp = rms(spread_psi, 1);
  std::printf("| dpsi (rad) | %.5f | %.5f | %.5f |\n", bp, spp, std::hypot(bp, spp));
  std::printf("\ndpsi / (dx, dy) root-mean-square ratio: %.3g (the table's --psi-ratio)\n",
              std::hypot(bp, spp) / std::hypot(b, sp));
}

}  // namespace
}  // namespace glimpse

int main(int argc, char** argv) {
  CLI::App app{"Fréchet mean of a perturbed reference, against the precision of a trained policy"};
  int layouts = 100, repeats = 5, stride = 4, samples = 1, model_layouts = 20, every = 97,
      draws = 6;
  double psi_ratio = 0.12;
  uint64_t seed = 1000;
  std::vector<double> sigmas{0.0, 0.025, 0.05, 0.075, 0.1, 0.125, 0.15, 0.2};
  std::string model;
  bool model_only = false;
  double r_obs = 0.0, theta_obs = 0.0;
  app.add_option("--layouts", layouts, "paper-policy layouts (default 100)");
  app.add_option("--seed", seed, "layouts and detections, as rollout --seed (default 1000)");
  auto* r = app.add_option("--r-obs", r_obs, "observation range (default paper-policy's 70)");
  auto* th = app.add_option("--theta-obs", theta_obs, "half-angle (default 0.5236)");
  app.add_option("--repeats", repeats, "error draws per layout and sigma (default 5)");
  app.add_option("--stride", stride, "simulation steps a decision (default 4)");
  app.add_option("--sigmas", sigmas, "errors on dx and dy, in world units");
  app.add_option("--psi-ratio", psi_ratio, "dpsi error per unit of dx, dy error (default 0.12)");
  app.add_option("--model", model, "also measure this model's per-decision error");
  app.add_option("--samples", samples, "the model's samples a decision, medoid (default 1)");
  app.add_option("--model-layouts", model_layouts, "layouts for the model (default 20)");
  app.add_option("--every", every, "steps between the model's decisions (default 97)");
  app.add_option("--draws", draws, "diffusion draws a decision (default 6)");
  app.add_flag("--model-only", model_only, "skip the perturbed-reference table");
  CLI11_PARSE(app, argc, argv);
  try {
    if (layouts < 1 || repeats < 1 || stride < 1 || samples < 1 || model_layouts < 1 ||
        every < 1 || draws < 2)
      throw std::invalid_argument(
          "--layouts, --repeats, --stride, --samples, --model-layouts and --every must be >= 1, "
          "--draws >= 2");
    for (const double sigma : sigmas)
      if (!(sigma >= 0.0 && std::isfinite(sigma)))
        throw std::invalid_argument("--sigmas: every sigma must be finite and >= 0");
    if (model_only && model.empty()) throw std::invalid_argument("--model-only needs --model");
    if (!(psi_ratio >= 0.0 && std::isfinite(psi_ratio)))
      throw std::invalid_argument("--psi-ratio must be finite and >= 0");
    glimpse::Scenario scenario = glimpse::MakeScenario("paper-policy");
    if (!r->empty()) scenario.truth["r_obs"] = r_obs;
    if (!th->empty()) scenario.truth["theta_obs"] = theta_obs;
    const glimpse::Setting setting(std::move(scenario), seed);
    if (!model_only) glimpse::PrintBudget(setting, layouts, repeats, stride, psi_ratio, sigmas);
    if (!model.empty())
      glimpse::PrintModelError(setting, model, samples, model_layouts, every, draws);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "imitation_error_budget: %s\n", e.what());
    return 1;
  }
  return 0;
}
