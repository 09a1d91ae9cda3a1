#include "models/scenario.h"

#include <stdexcept>

namespace glimpse {
namespace {

struct Named {
  const char* name;
  double r_obs, theta_obs, p_obs;
};

constexpr Named kScenarios[] = {
    {"paper-obs-1", 55, 0.392, 0.75},   {"paper-obs-2", 99, 0.785, 0.75},
    {"paper-obs-3", 22, 0.523, 0.75},   {"paper-obs-4", 70, 0.262, 0.75},
    {"paper-prob-1", 70, 0.5236, 0.2},  {"paper-prob-2", 70, 0.5236, 0.4},
    {"paper-prob-3", 70, 0.5236, 0.6},  {"paper-prob-4", 70, 0.5236, 0.8},
    {"paper-policy", 70, 0.5236, 1.0},
};

}  // namespace

Scenario PaperScenario(double r_obs, double theta_obs, double p_obs) {
  Scenario s;
  s.world.bounds = Box{Vec2(0, 0), Vec2(640, 480)};
  s.world.start.position = Vec2(100, 100);
  s.world.start.phi = s.world.start.psi = 0.0;
  s.world.goal = Vec2(600, 400);
  s.world.goal_tolerance = 15.0;
  s.truth = {{"r_obs", r_obs}, {"theta_obs", theta_obs}, {"p_obs", p_obs}};
  return s;
}

Scenario MakeScenario(const std::string& name) {
  for (const Named& n : kScenarios) {
    if (name == n.name) {
      Scenario s = PaperScenario(n.r_obs, n.theta_obs, n.p_obs);
      s.name = n.name;
      return s;
    }
  }
  std::string known;
  for (const std::string& k : KnownScenarios()) known += (known.empty() ? "" : ", ") + k;
  throw std::invalid_argument("unknown scenario '" + name + "'; known: " + known);
}

std::vector<std::string> KnownScenarios() {
  std::vector<std::string> names;
  for (const Named& n : kScenarios) names.push_back(n.name);
  return names;
}

}  // namespace glimpse
