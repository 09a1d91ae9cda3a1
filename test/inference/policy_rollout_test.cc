// MeasureTrajectory (inference/policy_rollout.h): the per-roll-out metrics on short
// hand-made paths whose answers are counted by hand; ExecuteDisplacement by hand, and
// fed the reference's own next steps it retraces the reference; CompareWithReference:
// the batch and the thread count change no bit of a roll-out.
#include "inference/policy_rollout.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <set>
#include <stdexcept>
#include <vector>

#include "inference/simulator.h"
#include "models/agent_model.h"
#include "models/scenario.h"
#include "models/diffusion/diffusion_policy.h"
#include "test/models/diffusion/small_diffusion_model.h"

namespace glimpse {
namespace {

World SmallWorld() {
  World w;
  w.bounds = Box{Vec2(0, 0), Vec2(100, 50)};
  w.goal = Vec2(90, 25);
  w.goal_tolerance = 5;
  w.obstacles = {Obstacle::Static(Vec2(50, 25), 10)};
  return w;
}

std::vector<AgentState> Path(std::initializer_list<Vec2> points) {
  std::vector<AgentState> states;
  for (const Vec2& p : points) states.push_back(AgentState{p, 0.0, 0.0});
  return states;
}

TEST(ExecuteDisplacementTest, SpreadsAPlanEvenlyOverItsStepsByHand) {
  World w = SmallWorld();
  std::vector<AgentState> states{AgentState{Vec2(10, 10), 0.3, 0.3}};
  int t = 7;
  EXPECT_FALSE(ExecuteDisplacement(w, Vec2(2, 0), 0.4, 4, true, 100, t, states));
  ASSERT_EQ(states.size(), 5u);
  EXPECT_EQ(t, 11);
  for (int j = 1; j <= 4; ++j) {
    EXPECT_NEAR(states[j].position.x(), 10 + 0.5 * j, 1e-12);
    EXPECT_NEAR(states[j].position.y(), 10, 1e-12);
    EXPECT_NEAR(states[j].psi, 0.3 + 0.1 * j, 1e-12);
    EXPECT_EQ(states[j].phi, states[j].psi);  // body-fixed sensor
  }
  // An independent sensor: the body faces the displacement, the sensor turns alone.
  EXPECT_FALSE(ExecuteDisplacement(w, Vec2(0, 3), 3.0, 2, false, 100, t, states));
  EXPECT_NEAR(states.back().phi, M_PI / 2, 1e-12);
  EXPECT_NEAR(states.back().psi, 0.7 + 3.0 - 2 * M_PI, 1e-12);  // wrapped
  // Stops on the step that reaches the goal (90, 25) within 5, or the step limit.
  std::vector<AgentState> near{AgentState{Vec2(80, 25), 0.0, 0.0}};
  t = 0;
  EXPECT_TRUE(ExecuteDisplacement(w, Vec2(8, 0), 0.0, 4, true, 100, t, near));
  EXPECT_EQ(near.size(), 4u);  // 82, 84, 86: the third is within 5 of 90
  EXPECT_EQ(t, 3);
  t = 98;
  EXPECT_TRUE(ExecuteDisplacement(w, Vec2(0, 1), 0.0, 4, true, 100, t, states));
  EXPECT_EQ(t, 100);
}

TEST(ExecuteDisplacementTest, TheReferencesOwnStepsRetraceTheReference) {
  // A plan that knows the reference's next 4 steps (noise-free, the same detections)
  // and is carried out as a roll-out carries out plans, in float as a network's plan
  // is: at every decision step the agent is where the reference is, to float rounding.
  // So what parts a learned policy from the reference is its plans, not the interface.
  const Scenario scenario = MakeScenario("paper-policy");
  const AgentModel agent = PaperAgentModel();
  const std::vector<double> params = ParametersFromMap(agent, scenario.truth);
  const auto detection = agent.observation->Bind(params);
  const TrajectorySpec spec{scenario.h, 600, {}};
  for (uint32_t layout : {0u, 1u, 2u}) {
    const World w = DrawLayout(scenario, 1000, layout);
    const std::vector<AgentState> ref = SimulateTrajectory(w, agent, params, spec, 1000, layout);
    std::vector<AgentState> states{w.start};
    int t = 0;
    while (t < spec.max_steps) {
      const AgentState from = states.back();
      const AgentState to =
          ContinueTrajectory(w, agent, *detection, spec, 1000, layout, from, t, 4).back();
      const Vec2 d(static_cast<float>(to.position.x() - from.position.x()),
                   static_cast<float>(to.position.y() - from.position.y()));
      const float dpsi = static_cast<float>(WrapAngle(to.psi - from.psi));
      if (ExecuteDisplacement(w, d, dpsi, 4, true, spec.max_steps, t, states)) break;
    }
    ASSERT_EQ(states.size(), ref.size()) << "layout " << layout;
    double worst = 0.0;
    for (size_t k = 0; k < ref.size(); k += 4)
      worst = std::max(worst, (states[k].position - ref[k].position).norm());
    EXPECT_LT(worst, 1e-3) << "layout " << layout;
    EXPECT_GT((ref.back().position - w.start.position).norm(), 100.0);  // it went somewhere
  }
}

TEST(MeasureTrajectoryTest, CountsGoalCollisionProximityAndLeavingByHand) {
  const World w = SmallWorld();
  RolloutOptions o;  // proximity within 20 of a centre, collision within the radius
  // Distances to the obstacle centre (50, 25): 40, 15 (near), 30, 40 (at the goal).
  const auto clear = Path({Vec2(10, 25), Vec2(50, 40), Vec2(80, 25), Vec2(90, 25)});
  TrajectoryMetrics m = MeasureTrajectory(w, clear, 1.0, o);
  EXPECT_TRUE(m.reached_goal);
  EXPECT_FALSE(m.collided);
  EXPECT_FALSE(m.left_world);
  EXPECT_DOUBLE_EQ(m.proximity_rate, 1.0 / 4.0);
  EXPECT_FALSE(m.started_in_obstacle);
  // Starting 8 from the centre, inside its radius of 10, and leaving it.
  const TrajectoryMetrics inside =
      MeasureTrajectory(w, Path({Vec2(42, 25), Vec2(30, 25), Vec2(90, 25)}), 1.0, o);
  EXPECT_TRUE(inside.started_in_obstacle);
  EXPECT_TRUE(inside.collided);
  // Entering it later collides without having started in it.
  const TrajectoryMetrics later =
      MeasureTrajectory(w, Path({Vec2(30, 25), Vec2(45, 25), Vec2(90, 25)}), 1.0, o);
  EXPECT_TRUE(later.collided);
  EXPECT_FALSE(later.started_in_obstacle);

  // 15 from the centre collides once the agent's radius reaches past 5.
  o.agent_radius = 6;
  EXPECT_TRUE(MeasureTrajectory(w, clear, 1.0, o).collided);
  o.agent_radius = 4;
  EXPECT_FALSE(MeasureTrajectory(w, clear, 1.0, o).collided);

  // A point on the edge of the bounds is inside; one a little past any edge is not.
  EXPECT_FALSE(
      MeasureTrajectory(w, Path({Vec2(0, 50), Vec2(100, 0)}), 1.0, o).left_world);
  for (const Vec2& out :
       {Vec2(-0.1, 25), Vec2(100.1, 25), Vec2(10, -0.1), Vec2(10, 50.1)}) {
    const TrajectoryMetrics left =
        MeasureTrajectory(w, Path({Vec2(10, 25), out, Vec2(90, 25)}), 1.0, o);
    EXPECT_TRUE(left.left_world) << out.transpose();
    EXPECT_TRUE(left.reached_goal);  // leaving and coming back still ends at the goal
  }
}

TEST(MeasureTrajectoryTest, MovingObstaclesAreWhereTheyAreAtEachStep) {
  World w = SmallWorld();
  // From (50, 25) at 10 units a second along x: at t = 0, 1, 2 s it is at x = 50, 60, 70.
  w.obstacles = {Obstacle::ConstantVelocity(Vec2(50, 25), Vec2(10, 0), 5, w.bounds)};
  const auto path = Path({Vec2(70, 25), Vec2(70, 35), Vec2(70, 28)});
  // With h = 1 the agent meets it at step 2 (3 from its centre, under the radius 5);
  // with h = 0.5 it is at x = 60 then, 10 away, and never nearer than 10.
  EXPECT_TRUE(MeasureTrajectory(w, path, 1.0, RolloutOptions{}).collided);
  EXPECT_FALSE(MeasureTrajectory(w, path, 0.5, RolloutOptions{}).collided);
}

TEST(MeasureTrajectoryTest, AnEmptyPathHasNothingToMeasure) {
  const TrajectoryMetrics m = MeasureTrajectory(SmallWorld(), {}, 1.0, RolloutOptions{});
  EXPECT_FALSE(m.reached_goal);
  EXPECT_FALSE(m.left_world);
  EXPECT_EQ(m.proximity_rate, 0.0);
}

TEST(CompareWithReferenceTest, APolicyThatPlansNonFiniteMovesIsAnError) {
  // A NaN weight (a damaged file, a diverged training) makes every plan NaN. The
  // Fréchet distance's max and min drop NaN, so such roll-outs scored 0, a perfect
  // imitation.
  Scenario scenario = MakeScenario("paper-policy");
  scenario.max_steps = 40;
  DiffusionModel model = SmallDiffusionModel();
  for (auto& [name, tensor] : model.weights)
    std::fill(tensor.values.begin(), tensor.values.end(), NAN);
  const DiffusionPolicy policy(model, "ddim-4", 0, 1.0, 1, DiffusionPolicy::Consensus::kMean);
  RolloutOptions options;
  options.trajectories = 2;
  options.threads = 1;
  try {
    CompareWithReference(scenario, policy, options);
    ADD_FAILURE() << "no error";
  } catch (const std::runtime_error& e) {
    EXPECT_STREQ(e.what(),
                 "the learned policy planned a non-finite action (layout 0, decision 1)");
  }
}

TEST(CompareWithReferenceTest, BatchAndThreadsChangeNoBit) {
  // A small random network on short paper-policy roll-outs, planned one at a time on
  // one thread against batches of 3 on two threads: the same states to the bit, so the
  // same distances and outcomes. The goal is moved near the start, so some roll-outs
  // end early and batches run ragged and refill.
  Scenario scenario = MakeScenario("paper-policy");
  scenario.max_steps = 120;
  scenario.world.goal = scenario.world.start.position + Vec2(10.0, 0.0);
  DiffusionModel model = SmallDiffusionModel();
  model.policy.executed_actions = 2;
  // With several samples a decision too (their mean): a decision's samples share its
  // batch.
  for (int samples : {1, 3}) {
    SCOPED_TRACE("samples " + std::to_string(samples));
    // The mean of this random network's plans moves the agent less far, so some
    // roll-outs end early only with a tolerance just under the goal's distance of 10.
    scenario.world.goal_tolerance = samples == 1 ? 5.0 : 9.0;
    const DiffusionPolicy policy(model, "ddim-4", 0, 1.0, samples,
                                 DiffusionPolicy::Consensus::kMean);
    RolloutOptions one;
    one.trajectories = 7;
    one.threads = 1;
    one.batch = 1;
    one.keep_trajectories = true;
    RolloutOptions batched = one;
    batched.threads = 2;
    batched.batch = 3;
    const PolicyComparison a = CompareWithReference(scenario, policy, one);
    const PolicyComparison b = CompareWithReference(scenario, policy, batched);
    ASSERT_EQ(a.learned_trajectories.size(), 7u);
    for (size_t i = 0; i < 7; ++i) {
      const auto& sa = a.learned_trajectories[i].states;
      const auto& sb = b.learned_trajectories[i].states;
      ASSERT_EQ(sa.size(), sb.size()) << "layout " << i;
      for (size_t t = 0; t < sa.size(); ++t) {
        ASSERT_EQ(sa[t].position, sb[t].position) << "layout " << i << " step " << t;
        ASSERT_EQ(sa[t].psi, sb[t].psi) << "layout " << i << " step " << t;
      }
    }
    EXPECT_EQ(a.frechet, b.frechet);
    // One roll-out on its own (RolloutTrajectory) is the same roll-out.
    const AgentModel agent = PaperAgentModel();
    const auto detection = agent.observation->Bind(ParametersFromMap(agent, scenario.truth));
    DiffusionPolicy single = policy;
    const std::vector<AgentState> alone =
        RolloutTrajectory(DrawLayout(scenario, one.seed, 4), *detection, single, scenario.h,
                          scenario.max_steps, one.seed, 4);
    ASSERT_EQ(alone.size(), a.learned_trajectories[4].states.size());
    for (size_t t = 0; t < alone.size(); ++t)
      ASSERT_EQ(alone[t].position, a.learned_trajectories[4].states[t].position) << t;
    std::set<size_t> lengths;
    for (const Trajectory& t : a.learned_trajectories) lengths.insert(t.states.size());
    EXPECT_GE(lengths.size(), 2u);  // some ended before others
    // Not all the same path: the layouts differ.
    EXPECT_NE(a.learned_trajectories[0].states.back().position,
              a.learned_trajectories[1].states.back().position);
    // A run in parts: layouts 4 and 5 alone are the whole run's 4 and 5.
    RolloutOptions part = one;
    part.first_layout = 4;
    part.trajectories = 2;
    const PolicyComparison c = CompareWithReference(scenario, policy, part);
    ASSERT_EQ(c.frechet.size(), 2u);
    EXPECT_EQ(c.frechet[0], a.frechet[4]);
    EXPECT_EQ(c.frechet[1], a.frechet[5]);
    EXPECT_EQ(c.learned_trajectories[1].states.back().position,
              a.learned_trajectories[5].states.back().position);
    EXPECT_EQ(c.frechet_floor_at_goal[1], a.frechet_floor_at_goal[5]);
    RolloutOptions bad = one;
    bad.batch = 0;
    EXPECT_THROW(CompareWithReference(scenario, policy, bad), std::invalid_argument);
    // Layout indices are 32 bits; a first layout near 2^64 once wrapped the sum past
    // the check and rolled out layouts from 0.
    for (const uint64_t first : {uint64_t{0xffffffff}, ~uint64_t{0}}) {
      RolloutOptions past = part;
      past.first_layout = first;
      EXPECT_THROW(CompareWithReference(scenario, policy, past), std::invalid_argument) << first;
    }
  }
}

}  // namespace
}  // namespace glimpse
