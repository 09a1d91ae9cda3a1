// Tests for inference/profile_likelihood.h: the exact profile against the engine's
// Evaluate piece by piece, for r_obs and theta_obs; the ProfileCurve accessors on a
// hand-built curve; and the errors.
#include "inference/profile_likelihood.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "models/agent_model.h"
#include "models/geometry.h"
#include "models/policy.h"
#include "test/inference/small_paper_dataset.h"

namespace glimpse {
namespace {

using ::testing::HasSubstr;

// The profile and Evaluate sum the same terms in a different order.
constexpr double kRelativeTolerance = 1e-9;
// Pieces compared per profile, spread evenly over the curve (all when fewer).
constexpr size_t kMaxComparedPieces = 2000;

const std::vector<double> kTruth = {40.0, 0.5, 0.7};
const std::vector<double> kLower = {20.0, 0.25, 0.3};
const std::vector<double> kUpper = {70.0, 1.0, 1.0};

std::shared_ptr<const Dataset> SmallData() {
  static const auto data = [] {
    return testing::SmallPaperDataset({.r_obs = 40.0, .theta_obs = 0.5, .p_obs = 0.7,
                                       .trajectories = 4, .max_steps = 500, .seed = 31});
  }();
  return data;
}

// One thread: the datasets are tiny, and a second thread only waits on a busy machine.
LikelihoodOptions Options() {
  LikelihoodOptions options;
  options.threads = 1;
  return options;
}

TrajectoryLikelihood MakeEngine(const LikelihoodOptions& options = Options()) {
  return TrajectoryLikelihood(SmallData(), PaperAgentModel(), kLower, kUpper, options);
}

double EvaluateAt(const TrajectoryLikelihood& engine, std::vector<double> params, int index,
                  double value) {
  params[index] = value;
  return engine.Evaluate(params).log_likelihood;
}

void ExpectProfileMatchesEvaluate(const TrajectoryLikelihood& engine,
                                  const std::vector<double>& params, int index, double lower,
                                  double upper) {
  const ProfileCurve curve = ExactProfile(engine, params, index, lower, upper);
  EXPECT_EQ(curve.parameter, index == 0 ? "r_obs" : "theta_obs");
  EXPECT_EQ(curve.lower, lower);
  EXPECT_EQ(curve.upper, upper);
  ASSERT_EQ(curve.breakpoints.size(), curve.values.size());
  ASSERT_FALSE(curve.breakpoints.empty());
  EXPECT_EQ(curve.breakpoints.front(), lower);
  // A step function with many steps across this range.
  EXPECT_GT(curve.values.size(), 20u);
  for (size_t k = 1; k < curve.breakpoints.size(); ++k) {
    EXPECT_LT(curve.breakpoints[k - 1], curve.breakpoints[k]) << "breakpoint " << k;
    EXPECT_LE(curve.breakpoints[k], upper) << "breakpoint " << k;
  }
  const size_t n = curve.values.size();
  const size_t stride = std::max<size_t>(1, n / kMaxComparedPieces);
  size_t compared = 0;
  for (size_t k = 0; k < n; k += stride) {
    const auto [a, b] = curve.Piece(k);
    const double mid = 0.5 * (a + b);
    const double expected = EvaluateAt(engine, params, index, mid);
    EXPECT_NEAR(curve.values[k], expected, kRelativeTolerance * std::abs(expected))
        << curve.parameter << " piece " << k << " of " << n << " [" << a << ", " << b << ")";
    ++compared;
  }
  EXPECT_GE(compared, std::min(n, kMaxComparedPieces / 2));
  // Both ends: the first piece holds at `lower`, the last closes at `upper`.
  const double at_lower = EvaluateAt(engine, params, index, lower);
  const double at_upper = EvaluateAt(engine, params, index, upper);
  EXPECT_NEAR(curve.values.front(), at_lower, kRelativeTolerance * std::abs(at_lower));
  EXPECT_NEAR(curve.values.back(), at_upper, kRelativeTolerance * std::abs(at_upper));
  // The best piece is the largest value, and its midpoint evaluates to it.
  const double best = EvaluateAt(engine, params, index, curve.Best());
  EXPECT_EQ(curve.values[curve.ArgMax()], *std::max_element(curve.values.begin(), curve.values.end()));
  EXPECT_NEAR(best, curve.values[curve.ArgMax()], kRelativeTolerance * std::abs(best));
}

// The steps sit exactly at the breakpoints: just above breakpoint k the engine gives
// piece k's value, just below piece k - 1's. `probe` (absolute) is added to a relative
// 1e-9; pieces narrower than twice the probe are skipped.
void ExpectStepsAtTheBreakpoints(const TrajectoryLikelihood& engine,
                                 const std::vector<double>& params, int index, double lower,
                                 double upper, double probe) {
  const ProfileCurve curve = ExactProfile(engine, params, index, lower, upper);
  size_t checked = 0;
  for (size_t k = 1; k < curve.values.size(); ++k) {
    const double at = curve.breakpoints[k], offset = 1e-9 * at + probe;
    const auto [a0, b0] = curve.Piece(k - 1);
    const auto [a1, b1] = curve.Piece(k);
    if (b0 - a0 <= 2.0 * offset || b1 - a1 <= 2.0 * offset) continue;
    const double above = EvaluateAt(engine, params, index, at + offset);
    const double below = EvaluateAt(engine, params, index, at - offset);
    EXPECT_NEAR(above, curve.values[k], kRelativeTolerance * std::abs(above))
        << curve.parameter << " just above breakpoint " << k << " = " << at;
    EXPECT_NEAR(below, curve.values[k - 1], kRelativeTolerance * std::abs(below))
        << curve.parameter << " just below breakpoint " << k << " = " << at;
    ++checked;
  }
  EXPECT_GT(checked, curve.values.size() / 2);
}

TEST(ExactProfileTest, RangeStepsSitAtTheBreakpoints) {
  ExpectStepsAtTheBreakpoints(MakeEngine(), kTruth, 0, 25.0, 65.0, 1e-9);
}

// With the theta_obs thresholds taken from the float-rounded distance, the steps were
// up to ~2e-6 rad off the breakpoints (see test/models/cone_threshold_test.cc).
TEST(ExactProfileTest, AngleStepsSitAtTheBreakpoints) {
  ExpectStepsAtTheBreakpoints(MakeEngine(), kTruth, 1, 0.3, 0.9, 1e-9);
}

TEST(ExactProfileTest, RangeProfileMatchesEvaluate) {
  const auto engine = MakeEngine();
  ExpectProfileMatchesEvaluate(engine, kTruth, 0, 25.0, 65.0);
  ExpectProfileMatchesEvaluate(engine, {50.0, 0.7, 0.5}, 0, kLower[0], kUpper[0]);
}

TEST(ExactProfileTest, AngleProfileMatchesEvaluate) {
  const auto engine = MakeEngine();
  ExpectProfileMatchesEvaluate(engine, kTruth, 1, 0.3, 0.9);
  ExpectProfileMatchesEvaluate(engine, {60.0, 0.4, 0.9}, 1, kLower[1], kUpper[1]);
}

// With K = 2 on the wide box many steps have more than K candidates, so no table:
// Evaluate scores those with 3 or more active by Monte Carlo, and the profile must
// give the same value there (not the exact 2^|A| sum) with the same draws.
TEST(ExactProfileTest, LiveStepsBeyondKMatchEvaluatesMonteCarlo) {
  LikelihoodOptions options = Options();
  options.max_exact_candidates = 2;
  options.monte_carlo_draws = 32;  // fewer live policy calls; the draws are shared anyway
  options.seed = 5;
  const auto engine = MakeEngine(options);
  ASSERT_GT(engine.cache().live_steps, 0u);
  // Only the widest cones of the box reach 3 candidates at once on this dataset.
  const std::vector<double> wide = {kUpper[0], kUpper[1], 0.7};
  ASSERT_GT(engine.Evaluate(wide).monte_carlo_steps, 0u) << "no step has 3 or more active";
  ExpectProfileMatchesEvaluate(engine, wide, 0, 50.0, kUpper[0]);
  ExpectProfileMatchesEvaluate(engine, wide, 1, kLower[1], kUpper[1]);
}

TEST(ExactProfileTest, ProfileOfTheTruthPeaksNearIt) {
  const auto engine = MakeEngine();
  const ProfileCurve r = ExactProfile(engine, kTruth, 0, 25.0, 65.0);
  const ProfileCurve theta = ExactProfile(engine, kTruth, 1, 0.3, 0.9);
  // The maximiser of each conditional profile is within a few percent of the truth,
  // and its 95% interval is a proper sub-interval.
  EXPECT_NEAR(r.Best(), kTruth[0], 0.05 * kTruth[0]);
  EXPECT_NEAR(theta.Best(), kTruth[1], 0.05 * kTruth[1]);
  for (const ProfileCurve* c : {&r, &theta}) {
    const auto [lo, hi] = c->Interval(1.92);
    EXPECT_LE(lo, c->Best());
    EXPECT_GE(hi, c->Best());
    EXPECT_LT(hi - lo, 0.5 * (c->upper - c->lower)) << c->parameter;
  }
}

TEST(ExactProfileTest, IsBitIdenticalOnOneAndTwoThreads) {
  LikelihoodOptions two = Options();
  two.threads = 2;
  const auto a = ExactProfile(MakeEngine(), kTruth, 0, 25.0, 65.0);
  const auto b = ExactProfile(MakeEngine(two), kTruth, 0, 25.0, 65.0);
  EXPECT_EQ(a.breakpoints, b.breakpoints);
  EXPECT_EQ(a.values, b.values);
}

// ---------------------------------------------------------------------------------
// The curve's accessors.

ProfileCurve HandBuilt(std::vector<double> breakpoints, std::vector<double> values,
                       double upper) {
  ProfileCurve c;
  c.breakpoints = std::move(breakpoints);
  c.values = std::move(values);
  c.lower = c.breakpoints.front();
  c.upper = upper;
  return c;
}

TEST(ProfileCurveTest, PieceArgMaxAndBest) {
  const ProfileCurve c = HandBuilt({0.0, 1.0, 2.0, 4.0}, {-10.0, -3.0, -3.5, -8.0}, 5.0);
  EXPECT_EQ(c.Piece(0), std::make_pair(0.0, 1.0));
  EXPECT_EQ(c.Piece(2), std::make_pair(2.0, 4.0));
  EXPECT_EQ(c.Piece(3), std::make_pair(4.0, 5.0));  // the last piece closes at upper
  EXPECT_EQ(c.ArgMax(), 1u);
  EXPECT_EQ(c.Best(), 1.5);
  // Ties: the first piece with the largest value.
  const ProfileCurve tie = HandBuilt({0.0, 1.0, 2.0, 4.0}, {-3.0, -1.0, -1.0, -5.0}, 5.0);
  EXPECT_EQ(tie.ArgMax(), 1u);
  EXPECT_EQ(tie.Best(), 1.5);
  // The last piece can be the best.
  const ProfileCurve last = HandBuilt({0.0, 1.0, 2.0, 4.0}, {-3.0, -2.0, -1.5, -1.0}, 5.0);
  EXPECT_EQ(last.ArgMax(), 3u);
  EXPECT_EQ(last.Best(), 4.5);
  // One piece: the whole range.
  const ProfileCurve one = HandBuilt({2.0}, {-7.0}, 3.0);
  EXPECT_EQ(one.ArgMax(), 0u);
  EXPECT_EQ(one.Best(), 2.5);
  EXPECT_EQ(one.Interval(0.0), std::make_pair(2.0, 3.0));
}

TEST(ProfileCurveTest, IntervalIsTheHullOfThePiecesAboveTheCut) {
  const ProfileCurve c = HandBuilt({0.0, 1.0, 2.0, 4.0}, {-10.0, -3.0, -3.5, -8.0}, 5.0);
  EXPECT_EQ(c.Interval(0.0), std::make_pair(1.0, 2.0));   // the best piece alone
  EXPECT_EQ(c.Interval(0.5), std::make_pair(1.0, 4.0));   // at the cut: included
  EXPECT_EQ(c.Interval(0.49), std::make_pair(1.0, 2.0));  // just above: not
  EXPECT_EQ(c.Interval(5.0), std::make_pair(1.0, 5.0));
  EXPECT_EQ(c.Interval(100.0), std::make_pair(0.0, 5.0));
  // Not contiguous: the hull spans the low piece between.
  const ProfileCurve gap = HandBuilt({0.0, 1.0, 2.0, 4.0}, {-3.0, -10.0, -3.2, -20.0}, 5.0);
  EXPECT_EQ(gap.Interval(0.5), std::make_pair(0.0, 4.0));
}

// ---------------------------------------------------------------------------------
// Errors.

std::string ProfileError(const TrajectoryLikelihood& engine, const std::vector<double>& params,
                         int index, double lower, double upper) {
  try {
    ExactProfile(engine, params, index, lower, upper);
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(ExactProfileTest, ParameterWithoutThresholdIsNamed) {
  const auto engine = MakeEngine();
  ASSERT_FALSE(engine.cache().candidates.empty());
  const std::string error = ProfileError(engine, kTruth, 2, 0.4, 0.9);
  EXPECT_THAT(error, HasSubstr("p_obs"));
  EXPECT_THAT(error, HasSubstr("no threshold"));
}

TEST(ExactProfileTest, RangeOutsideTheEngineBoxIsNamed) {
  const auto engine = MakeEngine();
  for (const auto& [lo, hi] : {std::pair{10.0, 65.0}, std::pair{25.0, 80.0}}) {
    const std::string error = ProfileError(engine, kTruth, 0, lo, hi);
    EXPECT_THAT(error, HasSubstr("r_obs"));
    EXPECT_THAT(error, HasSubstr("inside the engine's box"));
  }
  EXPECT_THAT(ProfileError(engine, kTruth, 1, 0.2, 0.9), HasSubstr("theta_obs"));
  EXPECT_THAT(ProfileError(engine, kTruth, 1, 0.9, 0.3), HasSubstr("non-empty"));
  EXPECT_THAT(ProfileError(engine, kTruth, 0, 40.0, 40.0), HasSubstr("non-empty"));
  EXPECT_EQ(ProfileError(engine, kTruth, 0, kLower[0], kUpper[0]), "(no error)");
}

// The parameters held fixed are checked as Evaluate checks them: outside the box the
// cache lacks candidates they detect, and p_obs = 1.5 would weigh subsets negatively.
TEST(ExactProfileTest, FixedParametersOutsideTheEngineBoxAreNamed) {
  const auto engine = MakeEngine();
  const std::string p_obs = ProfileError(engine, {40.0, 0.5, 1.5}, 0, kLower[0], kUpper[0]);
  EXPECT_THAT(p_obs, HasSubstr("p_obs = 1.5"));
  EXPECT_THAT(p_obs, HasSubstr("outside the engine's box"));
  EXPECT_THAT(ProfileError(engine, {40.0, 1.2, 0.7}, 0, kLower[0], kUpper[0]),
              HasSubstr("theta_obs = 1.2"));
  EXPECT_THAT(ProfileError(engine, {90.0, 0.5, 0.7}, 1, kLower[1], kUpper[1]),
              HasSubstr("r_obs = 90"));
  // The profiled coordinate's own value is replaced, so it may lie anywhere.
  EXPECT_EQ(ProfileError(engine, {90.0, 0.5, 0.7}, 0, kLower[0], kUpper[0]), "(no error)");
  EXPECT_THAT(ProfileError(engine, {40.0, 0.5}, 0, kLower[0], kUpper[0]),
              HasSubstr("expected 3 parameters"));
}

// The reference policy, except that at one step, having detected nothing, it acts
// impossibly (an infinite speed): that step's term is -inf wherever no obstacle can be
// detected there, finite once one can.
class ImpossibleWhenBlindAt final : public Policy {
 public:
  explicit ImpossibleWhenBlindAt(double time) : time_(time) {}
  Action Act(const AgentState& state, const PolicyContext& context,
             std::span<const DetectedObstacle> detected) const override {
    Action u = reference_->Act(state, context, detected);
    if (detected.empty() && context.time == time_) u[0] = std::numeric_limits<double>::infinity();
    return u;
  }
  std::string name() const override { return reference_->name(); }

 private:
  double time_;
  std::shared_ptr<const Policy> reference_ = PaperAgentModel().policy;
};

// A step whose term goes from -inf to finite along r_obs: the sweep once replaced it by
// subtraction (-inf - -inf), and every piece from there on was NaN.
TEST(ExactProfileTest, AStepThatTurnsFiniteDoesNotPoisonTheRestOfTheCurve) {
  const auto data = testing::SmallPaperDataset({.r_obs = 40.0, .theta_obs = 0.5, .p_obs = 0.7,
                                                .trajectories = 1, .max_steps = 500, .seed = 31});
  const Trajectory& traj = data->trajectories[0];
  // A step whose nearest obstacle edge, straight ahead, lies between r_obs 25 and 60,
  // and no edge nearer than 22 anywhere: nothing detectable at r_obs = 20.
  double time = -1.0;
  for (size_t t = 0; t + 1 < traj.states.size() && time < 0.0; ++t) {
    const AgentState& x = traj.states[t];
    double nearest = 1e300;
    bool ahead = false;
    for (const Obstacle& o : traj.world.obstacles) {
      const Vec2 d = o.CentreAt(static_cast<double>(t)) - x.position;
      const double edge = d.norm() - o.radius();
      nearest = std::min(nearest, edge);
      if (edge > 25.0 && edge < 60.0 &&
          std::abs(WrapAngle(std::atan2(d.y(), d.x()) - x.psi)) < 0.2)
        ahead = true;
    }
    if (ahead && nearest > 22.0) time = static_cast<double>(t);
  }
  ASSERT_GE(time, 0.0) << "no such step in this trajectory";
  AgentModel model = PaperAgentModel();
  model.policy = std::make_shared<ImpossibleWhenBlindAt>(time);
  const TrajectoryLikelihood engine(data, model, kLower, kUpper, Options());
  ASSERT_EQ(EvaluateAt(engine, kTruth, 0, kLower[0]), -std::numeric_limits<double>::infinity());
  ASSERT_TRUE(std::isfinite(EvaluateAt(engine, kTruth, 0, kUpper[0])));
  const ProfileCurve curve = ExactProfile(engine, kTruth, 0, kLower[0], kUpper[0]);
  size_t finite = 0;
  for (size_t k = 0; k < curve.values.size(); ++k) {
    const double mid = k + 1 < curve.breakpoints.size()
                           ? 0.5 * (curve.breakpoints[k] + curve.breakpoints[k + 1])
                           : 0.5 * (curve.breakpoints[k] + kUpper[0]);
    const double v = curve.values[k], truth = EvaluateAt(engine, kTruth, 0, mid);
    ASSERT_FALSE(std::isnan(v)) << "piece " << k << " at r_obs " << mid;
    if (std::isfinite(truth)) {
      ++finite;
      EXPECT_NEAR(v, truth, kRelativeTolerance * std::abs(truth)) << "piece " << k;
    } else {
      EXPECT_EQ(v, truth) << "piece " << k;
    }
  }
  EXPECT_GT(finite, 0u);
  EXPECT_EQ(curve.values.front(), -std::numeric_limits<double>::infinity());
}

TEST(ExactProfileTest, OtherMisuse) {
  EXPECT_THAT(ProfileError(MakeEngine(), kTruth, 3, 0.4, 0.9), HasSubstr("index out of range"));
  EXPECT_THAT(ProfileError(MakeEngine(), kTruth, -1, 0.4, 0.9), HasSubstr("index out of range"));
  try {  // read params[index] before the check did
    ExactProfileAround(MakeEngine(), kTruth, 7, 0.4, 0.9, 0.1);
    ADD_FAILURE() << "a bad index was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_THAT(std::string(e.what()), HasSubstr("index out of range"));
  }
  LikelihoodOptions mc = Options();
  mc.force_monte_carlo = true;
  EXPECT_THAT(ProfileError(MakeEngine(mc), kTruth, 0, 25.0, 65.0), HasSubstr("force_monte_carlo"));
}

}  // namespace
}  // namespace glimpse
