#include "models/observation_space_check.h"

#include <cmath>
#include <random>
#include <set>
#include <sstream>
#include <stdexcept>

#include "models/error_text.h"
#include "models/geometry.h"

namespace glimpse {
namespace {

std::string Vector(std::span<const double> v) {
  std::ostringstream s;
  s.precision(9);
  s << "(";
  for (size_t i = 0; i < v.size(); ++i) s << (i ? ", " : "") << v[i];
  return s.str() + ")";
}

std::string Disc(const SensedObstacle& o) {
  std::ostringstream s;
  s.precision(9);
  s << "disc at (" << o.x << ", " << o.y << ") radius " << o.radius;
  return s.str();
}

// Collects each kind of failure once; the witness is only written for the first.
class Report {
 public:
  template <typename Witness>
  void Fail(const std::string& kind, Witness&& witness) {
    if (seen_.insert(kind).second) problems_.push_back(kind + ": " + witness());
  }
  void Fail(const std::string& kind, const char* witness) {
    Fail(kind, [witness] { return std::string(witness); });
  }
  std::vector<std::string> Take() { return std::move(problems_); }

 private:
  std::set<std::string> seen_;
  std::vector<std::string> problems_;
};

}  // namespace

std::vector<std::string> CheckObservationSpace(
    const ObservationSpace& space, const ObservationSpaceCheckOptions& options) {
  if (options.boxes < 1 || options.points_per_box < 1 || options.obstacles < 1 ||
      !(options.radius > 0.0) || !(options.extent >= 0.0))
    throw std::invalid_argument(
        "CheckObservationSpace: boxes, points_per_box and obstacles must be >= 1, radius > 0 "
        "and extent >= 0");
  Report report;
  const std::vector<ParameterSpec> specs = space.parameters();
  bool sound = !specs.empty();  // nothing can be sampled from unusable bounds
  if (specs.empty()) report.Fail("parameters", "the space lists no parameters");
  std::set<std::string> names;
  for (const ParameterSpec& s : specs) {
    std::string why;
    if (s.name.empty())
      why = "a parameter has no name";
    else if (s.name == "p_obs")
      why = "'p_obs' is the detection factor's parameter; rename it";
    else if (!names.insert(s.name).second)
      why = "'" + s.name + "' is listed twice";
    else if (!(std::isfinite(s.lower) && std::isfinite(s.upper) && s.lower < s.upper))
      why = "the default bounds of '" + s.name + "' are not finite with lower < upper";
    if (why.empty()) continue;
    report.Fail("parameters", [&] { return why; });
    sound = false;
  }
  if (!sound) return report.Take();

  const size_t n = specs.size();
  std::vector<double> full_lower(n), full_upper(n);
  for (size_t i = 0; i < n; ++i)
    full_lower[i] = specs[i].lower, full_upper[i] = specs[i].upper;
  double extent = options.extent;
  if (!(extent > 0.0)) {
    const double reach = space.Reach(full_upper);
    extent = std::isfinite(reach) ? 1.3 * reach + options.radius : 200.0;
  }

  std::mt19937_64 rng(options.seed);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::vector<double> lower(n), upper(n), point(n), probe(n);
  std::vector<SensedObstacle> discs(static_cast<size_t>(options.obstacles));
  std::vector<double> batch(discs.size());
  for (int b = 0; b < options.boxes; ++b) {
    for (size_t i = 0; i < n; ++i) {
      const double w = full_upper[i] - full_lower[i];
      const double a = full_lower[i] + w * unit(rng), c = full_lower[i] + w * unit(rng);
      // Every tenth box is a point; the others are random sub-intervals.
      lower[i] = std::min(a, c);
      upper[i] = b % 10 == 0 ? lower[i] : std::max(a, c);
    }
    for (SensedObstacle& o : discs) {
      const double r = extent * std::sqrt(unit(rng)), angle = 2.0 * kPi * unit(rng);
      o = MakeSensedObstacle(r * std::cos(angle), r * std::sin(angle), options.radius);
    }
    const double reach = space.Reach(upper);
    std::vector<char> may(discs.size()), always(discs.size());
    for (size_t k = 0; k < discs.size(); ++k) {
      may[k] = space.MayIntersect(discs[k], lower, upper);
      always[k] = space.AlwaysInside(discs[k], lower, upper);
    }
    for (int p = 0; p < options.points_per_box; ++p) {
      for (size_t i = 0; i < n; ++i)
        point[i] = lower[i] + (upper[i] - lower[i]) * unit(rng);
      std::unique_ptr<Membership> membership;
      try {
        membership = space.Bind(point);
      } catch (const std::exception& e) {
        report.Fail("Bind", [&] {
          return "throws at " + Vector(point) +
                 ", inside the default bounds: " + e.what();
        });
        continue;
      }
      membership->Weights(discs, batch);
      for (size_t k = 0; k < discs.size(); ++k) {
        const SensedObstacle& o = discs[k];
        const double w = membership->Weight(o);
        if (!(w >= 0.0 && w <= 1.0))
          report.Fail("Weight", [&] {
            return "is " + std::to_string(w) + " (not in [0, 1]) for " + Disc(o) +
                   " at " + Vector(point);
          });
        if (!(std::abs(batch[k] - w) <= 1e-12))
          report.Fail("Weights", [&] {
            return "batch weight " + std::to_string(batch[k]) + " differs from Weight " +
                   std::to_string(w) + " for " + Disc(o) + " at " + Vector(point);
          });
        if (w > 0.0 && !may[k])
          report.Fail("MayIntersect", [&] {
            return "false for " + Disc(o) + " in the box " + Vector(lower) + " to " +
                   Vector(upper) + ", but the weight at " + Vector(point) + " is " +
                   std::to_string(w);
          });
        if (w > 0.0 && o.distance - o.radius > reach)
          report.Fail("Reach", [&] {
            return std::to_string(reach) + " up to " + Vector(upper) + ", but " +
                   Disc(o) + " beyond it has weight " + std::to_string(w) + " at " +
                   Vector(point);
          });
        if (always[k] && w != 1.0)
          report.Fail("AlwaysInside", [&] {
            return "true for " + Disc(o) + " in the box " + Vector(lower) + " to " +
                   Vector(upper) + ", but the weight at " + Vector(point) + " is " +
                   std::to_string(w);
          });
        for (size_t i = 0; i < n; ++i) {
          const std::optional<double> tau =
              space.MembershipThreshold(o, static_cast<int>(i), point);
          if (!tau) continue;
          // A value on either side of the threshold, inside the default bounds.
          probe = point;
          probe[i] = full_lower[i] + (full_upper[i] - full_lower[i]) * unit(rng);
          const double expected = probe[i] >= *tau ? 1.0 : 0.0;
          double got = 0.0;
          try {
            got = space.Bind(probe)->Weight(o);
          } catch (const std::exception& e) {
            report.Fail("Bind", [&] {
              return "throws at " + Vector(probe) +
                     ", inside the default bounds: " + e.what();
            });
            continue;
          }
          if (got != expected)
            report.Fail("MembershipThreshold", [&] {
              return "says " + specs[i].name + " >= " + std::to_string(*tau) + " for " +
                     Disc(o) + " at " + Vector(point) + ", but the weight at " +
                     specs[i].name + " = " + ShownNumber(probe[i]) + " is " +
                     std::to_string(got);
            });
        }
      }
    }
  }
  return report.Take();
}

}  // namespace glimpse
