// CheckObservationSpace (models/observation_space_check.h): the cone passes, and each
// promise broken on purpose in an otherwise correct cone is reported, alone and by
// name.
#include "models/observation_space_check.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "models/cone_observation_space.h"

namespace glimpse {
namespace {

using ::testing::Contains;
using ::testing::ElementsAre;
using ::testing::HasSubstr;
using ::testing::StartsWith;

enum class Break {
  kNothing,
  kMayIntersect,  // never a candidate beyond 60 units
  kReach,         // reach 10 units short
  kAlwaysInside,  // always "surely inside"
  kThreshold,     // r_obs threshold 5 units late
  kWeightRange,   // -0.5 outside (so 0/1 thresholds break too)
  kBatch,         // the batch call drops the last weight
  kBind,          // throws for r_obs above 100
};

class BrokenCone final : public ObservationSpace {
 public:
  explicit BrokenCone(Break b) : break_(b) {}
  std::vector<ParameterSpec> parameters() const override { return cone_.parameters(); }
  bool MayIntersect(const SensedObstacle& o, std::span<const double> lower,
                    std::span<const double> upper) const override {
    if (break_ == Break::kMayIntersect && o.distance > 60.0f) return false;
    return cone_.MayIntersect(o, lower, upper);
  }
  double Reach(std::span<const double> upper) const override {
    return cone_.Reach(upper) - (break_ == Break::kReach ? 10.0 : 0.0);
  }
  bool AlwaysInside(const SensedObstacle& o, std::span<const double> lower,
                    std::span<const double> upper) const override {
    return break_ == Break::kAlwaysInside || cone_.AlwaysInside(o, lower, upper);
  }
  std::optional<double> MembershipThreshold(
      const SensedObstacle& o, int index, std::span<const double> params) const override {
    const auto tau = cone_.MembershipThreshold(o, index, params);
    if (break_ == Break::kThreshold && tau && index == 0 && std::isfinite(*tau))
      return *tau + 5.0;
    return tau;
  }
  std::unique_ptr<Membership> Bind(std::span<const double> params) const override {
    if (break_ == Break::kBind && params[0] > 100.0)
      throw std::invalid_argument("r_obs too big");
    return std::make_unique<BrokenWeights>(cone_.Bind(params), break_);
  }
  std::string name() const override { return "broken cone"; }

 private:
  class BrokenWeights final : public Membership {
   public:
    BrokenWeights(std::unique_ptr<Membership> cone, Break b)
        : cone_(std::move(cone)), break_(b) {}
    double Weight(const SensedObstacle& o) const override {
      const double w = cone_->Weight(o);
      return break_ == Break::kWeightRange && w == 0.0 ? -0.5 : w;
    }
    void Weights(std::span<const SensedObstacle> obstacles,
                 std::span<double> weights) const override {
      Membership::Weights(obstacles, weights);
      if (break_ == Break::kBatch && !weights.empty())
        weights.back() = 1.0 - weights.back();
    }

   private:
    std::unique_ptr<Membership> cone_;
    Break break_;
  };

  ConeObservationSpace cone_;
  Break break_;
};

TEST(ObservationSpaceCheckTest, TheConeKeepsEveryPromise) {
  EXPECT_THAT(CheckObservationSpace(ConeObservationSpace()), ElementsAre());
  EXPECT_THAT(CheckObservationSpace(BrokenCone(Break::kNothing)), ElementsAre());
}

TEST(ObservationSpaceCheckTest, EachBrokenPromiseIsReportedAloneAndByName) {
  const std::vector<std::pair<Break, std::string>> cases = {
      {Break::kMayIntersect, "MayIntersect: "},
      {Break::kReach, "Reach: "},
      {Break::kAlwaysInside, "AlwaysInside: "},
      {Break::kThreshold, "MembershipThreshold: "},
      {Break::kWeightRange, "Weight: "},
      {Break::kBatch, "Weights: "},
      {Break::kBind, "Bind: "}};
  for (const auto& [b, kind] : cases) {
    const auto problems = CheckObservationSpace(BrokenCone(b));
    EXPECT_THAT(problems, Contains(StartsWith(kind)));
    // A weight out of range also contradicts the thresholds; the rest break one promise.
    if (b != Break::kWeightRange) {
      EXPECT_EQ(problems.size(), 1u)
          << kind << " gave " << ::testing::PrintToString(problems);
    }
  }
}

class Parameters final : public ObservationSpace {
 public:
  explicit Parameters(std::vector<ParameterSpec> specs) : specs_(std::move(specs)) {}
  std::vector<ParameterSpec> parameters() const override { return specs_; }
  bool MayIntersect(const SensedObstacle&, std::span<const double>,
                    std::span<const double>) const override {
    return true;
  }
  std::unique_ptr<Membership> Bind(std::span<const double>) const override {
    throw std::logic_error("must not be sampled");
  }
  std::string name() const override { return "parameters only"; }

 private:
  std::vector<ParameterSpec> specs_;
};

TEST(ObservationSpaceCheckTest, UnusableParametersAreReportedWithoutSampling) {
  EXPECT_THAT(CheckObservationSpace(Parameters({})),
              ElementsAre(HasSubstr("lists no parameters")));
  EXPECT_THAT(CheckObservationSpace(Parameters({{"p_obs", 0.0, 1.0, ""}})),
              ElementsAre(HasSubstr("'p_obs' is the detection factor's")));
  EXPECT_THAT(
      CheckObservationSpace(Parameters({{"r", 0.0, 1.0, ""}, {"r", 0.0, 2.0, ""}})),
      ElementsAre(HasSubstr("'r' is listed twice")));
  EXPECT_THAT(CheckObservationSpace(Parameters({{"r", 1.0, 1.0, ""}})),
              ElementsAre(HasSubstr("default bounds of 'r'")));
}

TEST(ObservationSpaceCheckTest, RefusesOptionsOutOfRange) {
  for (auto bad : {+[](ObservationSpaceCheckOptions& o) { o.obstacles = -1; },
                   +[](ObservationSpaceCheckOptions& o) { o.boxes = 0; },
                   +[](ObservationSpaceCheckOptions& o) { o.radius = std::nan(""); }}) {
    ObservationSpaceCheckOptions options;
    bad(options);
    EXPECT_THROW(CheckObservationSpace(ConeObservationSpace(), options), std::invalid_argument);
  }
}

}  // namespace
}  // namespace glimpse
