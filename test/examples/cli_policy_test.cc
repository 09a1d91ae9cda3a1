// End-to-end tests of build/glimpse's diffusion-policy commands, train-policy and
// rollout, on a tiny network: good input, and bad input giving a one-line error, a
// non-zero exit and no output.
#include <nlohmann/json.hpp>
#include <utility>

#include "inference/frechet_distance.h"
#include "inference/policy_rollout.h"
#include "inference/simulator.h"
#include "models/diffusion/diffusion_model_file.h"
#include "test/examples/cli_test_fixture.h"

namespace glimpse::cli_test {
namespace {

// The diffusion policy end to end, on a tiny network: train-policy writes a model that
// rollout reads, and bad input gets a one-line error and no output.
TEST_F(CliTest, TrainPolicyThenRollout) {
  const fs::path model = dir_ / "tiny.gdp";
  fs::remove(model);
  const std::string train = "train-policy --data " + Data().string() + " --out " + model.string() +
                            " --steps 20 --down-dims 16,32 --frame-step 8 --threads 1 --json";
  const CommandResult r = Glimpse(train);
  ASSERT_EQ(r.status, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["steps"], 20);
  EXPECT_LT(j["validation_loss"].get<double>(), j["initial_validation_loss"].get<double>());
  EXPECT_TRUE(fs::exists(model));
  EXPECT_THAT(r.err, HasSubstr("step 20 / 20"));  // progress on stderr

  // Never overwritten without --force; the existing checkpoint is not silently reused.
  const std::string before = Slurp(model);
  ExpectOneLineError(Glimpse(train), "already exists");
  EXPECT_EQ(Slurp(model), before);
  fs::remove(model);
  ExpectOneLineError(Glimpse(train), "--resume");

  const CommandResult again = Glimpse(train + " --force");
  ASSERT_EQ(again.status, 0) << again.err;
  // --force replaces a model file and a checkpoint, never a file of the user's.
  const fs::path notes = dir_ / "notes.txt";
  std::ofstream(notes) << "mine";
  ExpectOneLineError(Glimpse(train + " --force --checkpoint " + notes.string()),
                     "notes.txt: exists and is not a glimpse output of this kind");
  const std::string elsewhere = " --checkpoint " + (dir_ / "elsewhere.ckpt").string();
  ExpectOneLineError(Glimpse("train-policy --data " + Data().string() + " --out " +
                             notes.string() + elsewhere + " --force"),
                     "notes.txt: exists and is not a glimpse output of this kind");
  EXPECT_EQ(Slurp(notes), "mine");
  const CommandResult resumed = Glimpse(train + " --resume --force");
  ASSERT_EQ(resumed.status, 0) << resumed.err;
  EXPECT_EQ(nlohmann::json::parse(resumed.out)["resumed_from"], 20);
  // A checkpoint that cannot go on is refused before the data is parsed (here it would
  // not parse: a state's field is not a number), in one line; other data is refused
  // too, while the same data in another folder resumes.
  const fs::path corrupt = dir_ / "corrupt_data";
  fs::remove_all(corrupt);
  fs::copy(Data(), corrupt, fs::copy_options::recursive);
  {
    std::string states = Slurp(corrupt / "trajectories.csv");
    states.replace(states.rfind('\n', states.size() - 2) + 1, 1, "x");
    std::ofstream(corrupt / "trajectories.csv") << states;
  }
  const std::string flags = " --out " + model.string() +
                            " --down-dims 16,32 --frame-step 8 --threads 1 --resume --force";
  const std::string other_data = "train-policy --data " + corrupt.string() + flags;
  ExpectOneLineError(Glimpse(other_data + " --steps 30"),
                     "tiny.gdp.ckpt: cannot resume: made with other options");
  ExpectOneLineError(Glimpse(other_data + " --steps 20 --frame agent"),
                     "tiny.gdp.ckpt: cannot resume: made with the demonstrations "
                     "{\"action_stride\":4,\"expert_labels\":false,\"frame\":\"world\"");
  ExpectOneLineError(Glimpse(other_data + " --steps 20"),
                     "tiny.gdp.ckpt: cannot resume: made with the data {\"meta.json\"");
  ExpectOneLineError(Glimpse("train-policy --data " + (dir_ / "nodata").string() + flags +
                             " --steps 20"),
                     "nodata: no such dataset folder");
  const fs::path moved = dir_ / "moved_data";
  fs::remove_all(moved);
  fs::copy(Data(), moved, fs::copy_options::recursive);
  const CommandResult from_copy =
      Glimpse("train-policy --data " + moved.string() + flags + " --steps 20 --json");
  ASSERT_EQ(from_copy.status, 0) << from_copy.err;
  EXPECT_EQ(nlohmann::json::parse(from_copy.out)["resumed_from"], 20);
  ExpectOneLineError(Glimpse(train + " --resume --force --checkpoint " +
                             (dir_ / "none.ckpt").string()),
                     "none.ckpt: no checkpoint to resume from");

  const CommandResult roll = Glimpse("rollout --model " + model.string() +
                                     " --trajectories 2 --threads 1 --seed 1000 --json");
  ASSERT_EQ(roll.status, 0) << roll.err;
  const auto k = nlohmann::json::parse(roll.out);
  for (const char* field : {"goal_rate", "collision_rate", "proximity_rate", "left_world_rate"}) {
    for (const auto& rates : {k, k["reference"]}) {
      EXPECT_GE(rates[field].get<double>(), 0.0) << field;
      EXPECT_LE(rates[field].get<double>(), 1.0) << field;
    }
  }
  // With seed 1000 the reference reaches the goal on the first layout and not on the
  // second (it ends 28 short), so the split below has one roll-out on each side.
  EXPECT_EQ(k["reference"]["goal_rate"].get<double>(), 0.5);
  EXPECT_EQ(k["frechet_normalized"]["per_trajectory"].size(), 2u);
  EXPECT_GE(k["frechet_normalized"]["mean"].get<double>(), 0.0);
  EXPECT_TRUE(k["frechet_normalized"]["std"].is_number());
  // The same seed gives the same roll-outs on one and two threads, in batches of 8
  // (the default) and of 1; --out changes nothing printed.
  const fs::path out = dir_ / "rollouts";
  fs::remove_all(out);
  const std::string two_threads = "rollout --model " + model.string() +
                                  " --trajectories 2 --threads 2 --batch 1 --seed 1000 --json "
                                  "--out " + out.string();
  const CommandResult two = Glimpse(two_threads);
  ASSERT_EQ(two.status, 0) << two.err;
  auto a = nlohmann::json::parse(two.out), b = k;
  EXPECT_EQ(a["batch"], 1);
  EXPECT_EQ(b["batch"], 8);
  for (auto* j : {&a, &b}) {
    j->erase("decisions_per_second");
    j->erase("batch");
  }
  EXPECT_EQ(a, b);
  // The second layout alone (--first-layout 1) is the second layout of the run.
  const CommandResult second = Glimpse("rollout --model " + model.string() +
                                       " --trajectories 1 --first-layout 1 --threads 1 "
                                       "--seed 1000 --json");
  ASSERT_EQ(second.status, 0) << second.err;
  const auto s = nlohmann::json::parse(second.out);
  EXPECT_EQ(s["first_layout"], 1);
  EXPECT_EQ(s["frechet_normalized"]["per_trajectory"][0],
            k["frechet_normalized"]["per_trajectory"][1]);
  EXPECT_EQ(s["reference"]["reached_goal"][0], k["reference"]["reached_goal"][1]);

  // The written roll-outs are the ones measured: against `simulate` with the same seed
  // (the reference's layouts and draws) they give the printed Frechet distances.
  const Dataset learned = ReadDataset(out.string());
  ASSERT_EQ(learned.trajectories.size(), 2u);
  EXPECT_EQ(learned.info.policy, "diffusion");
  EXPECT_EQ(learned.info.dynamics, "displacement");
  // The likelihood cannot score states the unicycle did not produce: estimate refuses.
  ExpectOneLineError(Glimpse("estimate --data " + out.string() + " --params r_obs"),
                     "meta.json: field 'dynamics' is 'displacement'");
  // Nor can the reference's noise-free moves relabel them: they are not its data.
  ExpectOneLineError(Glimpse("train-policy --data " + out.string() + " --out " +
                             (dir_ / "relabelled.gdp").string() + " --expert-labels"),
                     "meta.json: field 'policy' is 'diffusion'");
  EXPECT_FALSE(fs::exists(dir_ / "relabelled.gdp"));
  // Data seen through another observation space would teach detections its own model
  // never made: the demonstrations redraw them with the cone.
  {
    const fs::path other_space = dir_ / "other_space";
    fs::remove_all(other_space);
    fs::copy(out, other_space, fs::copy_options::recursive);
    auto meta = nlohmann::json::parse(Slurp(other_space / "meta.json"));
    meta["observation_space"] = "fading-cone";
    std::ofstream(other_space / "meta.json") << meta.dump();
    ExpectOneLineError(Glimpse("train-policy --data " + other_space.string() + " --out " +
                               (dir_ / "other_space.gdp").string()),
                       "meta.json: field 'observation_space' is 'fading-cone'");
    EXPECT_FALSE(fs::exists(dir_ / "other_space.gdp"));
  }
  EXPECT_EQ(learned.info.seed, 1000u);
  Scenario scenario = MakeScenario("paper-policy");
  scenario.trajectories = 2;
  SimulationOptions options;
  options.seed = 1000;
  const Dataset reference = SimulateScenario(scenario, PaperAgentModel(), options);
  for (size_t i = 0; i < 2; ++i) {
    const Trajectory& l = learned.trajectories[i];
    const Trajectory& r = reference.trajectories[i];
    ASSERT_EQ(l.world.obstacles.size(), r.world.obstacles.size());
    for (size_t o = 0; o < l.world.obstacles.size(); ++o)
      EXPECT_EQ(l.world.obstacles[o].CentreAt(0.0), r.world.obstacles[o].CentreAt(0.0));
    std::vector<Vec2> pl, pr;
    for (const AgentState& x : l.states) pl.push_back(x.position);
    for (const AgentState& x : r.states) pr.push_back(x.position);
    EXPECT_NEAR(NormalizedFrechet(pl, pr, l.world.start.position, l.world.goal),
                k["frechet_normalized"]["per_trajectory"][i].get<double>(), 1e-9);
  }
  // The split by the reference's success is over exactly the layouts where the
  // simulated reference ends at the goal.
  double sum = 0.0;
  int reached = 0;
  for (size_t i = 0; i < 2; ++i) {
    const Trajectory& r = reference.trajectories[i];
    const bool at_goal = r.world.GoalReached(r.states.back().position);
    EXPECT_EQ(k["reference"]["reached_goal"][i].get<bool>(), at_goal);
    // The learned outcomes are those of the written roll-outs.
    const Trajectory& l = learned.trajectories[i];
    const TrajectoryMetrics m = MeasureTrajectory(l.world, l.states, scenario.h, {});
    EXPECT_EQ(k["reached_goal"][i].get<bool>(), m.reached_goal);
    EXPECT_EQ(k["collided"][i].get<bool>(), m.collided);
    EXPECT_EQ(k["left_world"][i].get<bool>(), m.left_world);
    const TrajectoryMetrics mr = MeasureTrajectory(r.world, r.states, scenario.h, {});
    EXPECT_EQ(k["reference"]["collided"][i].get<bool>(), mr.collided);
    EXPECT_EQ(k["reference"]["left_world"][i].get<bool>(), mr.left_world);
    if (!at_goal) continue;
    sum += k["frechet_normalized"]["per_trajectory"][i].get<double>();
    ++reached;
  }
  const auto& split = k["frechet_normalized"]["where_reference_reached_goal"];
  EXPECT_EQ(split["trajectories"].get<int>(), reached);
  EXPECT_NEAR(split["mean"].get<double>(), sum / reached, 1e-12);
  // The floor under a roll-out that reaches the goal: 0 where the reference did; on the
  // second layout (28 short of the goal, 13 beyond its tolerance of 15, of a 583-unit
  // start-goal line) about 2.2, and a path that follows the reference and then steps to
  // the edge of the goal's disc attains it.
  const auto& floor = k["frechet_normalized"]["floor_reaching_goal"];
  ASSERT_EQ(floor["per_trajectory"].size(), 2u);
  EXPECT_EQ(floor["per_trajectory"][0].get<double>(), 0.0);
  EXPECT_NEAR(floor["per_trajectory"][1].get<double>(), 2.2, 0.2);
  EXPECT_NEAR(floor["mean"].get<double>(), floor["per_trajectory"][1].get<double>() / 2, 1e-12);
  {
    const Trajectory& r = reference.trajectories[1];
    std::vector<Vec2> pr, reaching;
    for (const AgentState& x : r.states) pr.push_back(x.position);
    reaching = pr;
    const Vec2 away = (pr.back() - r.world.goal).normalized();
    reaching.push_back(r.world.goal + r.world.goal_tolerance * away);
    ASSERT_TRUE(r.world.GoalReached(reaching.back()));
    EXPECT_NEAR(NormalizedFrechet(reaching, pr, r.world.start.position, r.world.goal),
                floor["per_trajectory"][1].get<double>(), 1e-9);
  }
  // An existing folder is never replaced without --force, and is left as it was.
  const std::string written = Slurp(out / "trajectories.csv");
  ExpectOneLineError(Glimpse(two_threads), "already exists");
  EXPECT_EQ(Slurp(out / "trajectories.csv"), written);

  // The split by a start no obstacle covers. Seed 1000's first two layouts keep
  // their obstacles off the start; seed 2000's first puts one on it (counted here from
  // the drawn layout, not from the roll-out), so its split is empty.
  const auto& clear = k["frechet_normalized"]["where_start_clear"];
  EXPECT_EQ(clear["trajectories"].get<int>(), 2);
  EXPECT_NEAR(clear["mean"].get<double>(), k["frechet_normalized"]["mean"].get<double>(), 1e-12);
  EXPECT_FALSE(k["started_in_obstacle"][0].get<bool>());
  const World covered = DrawLayout(scenario, 2000, 0);
  bool on_start = false;
  for (const Obstacle& o : covered.obstacles)
    on_start |= (o.CentreAt(0.0) - covered.start.position).norm() < o.radius();
  ASSERT_TRUE(on_start);
  const CommandResult first = Glimpse("rollout --model " + model.string() +
                                      " --trajectories 1 --threads 1 --seed 2000 --json");
  ASSERT_EQ(first.status, 0) << first.err;
  const auto f = nlohmann::json::parse(first.out);
  EXPECT_TRUE(f["started_in_obstacle"][0].get<bool>());
  EXPECT_TRUE(f["reference"]["started_in_obstacle"][0].get<bool>());
  EXPECT_TRUE(f["collided"][0].get<bool>());
  EXPECT_EQ(f["frechet_normalized"]["where_start_clear"]["trajectories"].get<int>(), 0);
  EXPECT_TRUE(f["frechet_normalized"]["where_start_clear"]["mean"].is_null());
}

// --conditioning cross_attention is recorded in the model file, and rollout runs the
// network the file describes.
TEST_F(CliTest, TrainPolicyWithCrossAttentionThenRollout) {
  const fs::path model = dir_ / "attention.gdp";
  fs::remove(model);
  fs::remove(model.string() + ".ckpt");
  const std::string train = "train-policy --data " + Data().string() + " --out " + model.string() +
                            " --steps 20 --down-dims 16,32 --frame-step 8 --threads 1 --json" +
                            " --conditioning cross_attention --attention-heads 2 --token-dim 8";
  const CommandResult r = Glimpse(train);
  ASSERT_EQ(r.status, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_LT(j["validation_loss"].get<double>(), j["initial_validation_loss"].get<double>());
  const std::string bytes = Slurp(model);
  EXPECT_THAT(bytes, HasSubstr(R"("conditioning":"cross_attention")"));
  EXPECT_THAT(bytes, HasSubstr(R"("attention_heads":2)"));
  EXPECT_THAT(bytes, HasSubstr(R"("cond_tokens":2)"));  // one token per observation frame
  const CommandResult roll = Glimpse("rollout --model " + model.string() +
                                     " --trajectories 1 --threads 1 --seed 3 --json");
  ASSERT_EQ(roll.status, 0) << roll.err;
  const auto k = nlohmann::json::parse(roll.out);
  EXPECT_GE(k["goal_rate"].get<double>(), 0.0);
  EXPECT_LE(k["goal_rate"].get<double>(), 1.0);

  const fs::path never = dir_ / "never_attention.gdp";
  ExpectOneLineError(Glimpse("train-policy --data " + Data().string() + " --out " + never.string() +
                             " --conditioning attention"),
                     "--conditioning 'attention'");
  ExpectOneLineError(Glimpse("train-policy --data " + Data().string() + " --out " + never.string() +
                             " --conditioning cross_attention --attention-heads 3"),
                     "attention_heads = 3");
  // The demonstrations' flags are refused before the data is read: this folder is none.
  const std::string no_data = "train-policy --data " + (dir_ / "not_read").string() + " --out " +
                              never.string();
  ExpectOneLineError(Glimpse(no_data + " --frame-step 0"), "--frame-step = 0; must be >= 1");
  ExpectOneLineError(Glimpse(no_data + " --action-stride 0"), "--action-stride = 0");
  ExpectOneLineError(Glimpse(no_data + " --validation-fraction 1"), "--validation-fraction");
  EXPECT_FALSE(fs::exists(never));
}

// --frame agent is recorded in the model file and rolled out; --goal-reached-only
// says how many trajectories it kept and refuses a dataset where none reached the goal.
TEST_F(CliTest, TrainPolicyInTheAgentFrameFromGoalReachingTrajectories) {
  const fs::path model = dir_ / "agent.gdp";
  fs::remove(model);
  fs::remove(model.string() + ".ckpt");
  const CommandResult r = Glimpse("train-policy --data " + Data().string() + " --out " +
                                  model.string() + " --steps 2 --down-dims 16,32 --frame-step 8" +
                                  " --threads 1 --frame agent --goal-reached-only");
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_THAT(r.err, HasSubstr("3 of 3 trajectories reached the goal"));
  EXPECT_THAT(Slurp(model), HasSubstr(R"("frame":"agent")"));
  const CommandResult roll = Glimpse("rollout --model " + model.string() +
                                     " --trajectories 1 --threads 1 --seed 3 --json");
  ASSERT_EQ(roll.status, 0) << roll.err;

  const fs::path never = dir_ / "never_agent.gdp";
  ExpectOneLineError(Glimpse("train-policy --data " + Data().string() + " --out " +
                             never.string() + " --frame body"),
                     "--frame 'body'");
  const fs::path stuck = dir_ / "stuck";
  WriteStandingStill(stuck, 2, 3);
  ExpectOneLineError(Glimpse("train-policy --data " + stuck.string() + " --out " + never.string() +
                             " --goal-reached-only"),
                     "no training trajectory reached the goal");
  EXPECT_FALSE(fs::exists(never));
}

TEST_F(CliTest, RolloutRefusesMissingCorruptAndMisshapenModels) {
  ExpectOneLineError(Glimpse("rollout --model " + (dir_ / "none.gdp").string()), "none.gdp");
  const fs::path junk = dir_ / "junk.gdp";
  std::ofstream(junk) << "not a model";
  ExpectOneLineError(Glimpse("rollout --model " + junk.string()), "junk.gdp");

  // A model whose network expects another observation size than its encoder gives.
  const fs::path model = dir_ / "shape.gdp";
  fs::remove(model);
  fs::remove(model.string() + ".ckpt");
  ASSERT_EQ(Glimpse("train-policy --data " + Data().string() + " --out " + model.string() +
                    " --steps 2 --down-dims 16,32 --frame-step 8 --threads 1")
                .status,
            0);
  std::string bytes = Slurp(model);
  const size_t at = bytes.find("\"max_obstacles\":5");
  ASSERT_NE(at, std::string::npos);
  bytes[at + 16] = '4';
  const fs::path other = dir_ / "other.gdp";
  std::ofstream(other, std::ios::binary) << bytes;
  ExpectOneLineError(Glimpse("rollout --model " + other.string()), "cond_dim");
  // A tensor under another name (the same length, so the header still parses): the
  // network misses a parameter, and the error names the file it is missing from.
  std::string renamed = Slurp(model);
  const size_t name = renamed.find("\"tensors\":[{\"name\":\"");
  ASSERT_NE(name, std::string::npos);
  renamed[name + 21] = 'Z';
  const fs::path misnamed = dir_ / "misnamed.gdp";
  std::ofstream(misnamed, std::ios::binary) << renamed;
  const CommandResult missing = Glimpse("rollout --model " + misnamed.string());
  ExpectOneLineError(missing, "is missing");
  ExpectOneLineError(missing, misnamed.string() + ": ");
  ExpectOneLineError(Glimpse("rollout --model " + model.string() + " --sampler fast"),
                     "sampler 'fast'");
  ExpectOneLineError(Glimpse("rollout --model " + model.string() + " --r-obs -3"), "r_obs");
  ExpectOneLineError(Glimpse("rollout --model " + model.string() + " --executed-actions 99"),
                     "executed_actions = 99");
  ExpectOneLineError(Glimpse("rollout --model " + model.string() + " --batch 0"),
                     "--batch = 0");
  ExpectOneLineError(Glimpse("rollout --model " + model.string() + " --samples 0"),
                     "--samples = 0");
  ExpectOneLineError(
      Glimpse("rollout --model " + model.string() + " --samples 3 --consensus median"),
      "consensus = 'median'");
  ExpectOneLineError(Glimpse("rollout --model " + model.string() + " --first-layout 3 --out " +
                             (dir_ / "parts").string()),
                     "--out writes layouts from 0");
  EXPECT_FALSE(fs::exists(dir_ / "parts"));
  // Several samples a decision: recorded in the JSON, and a different policy.
  const std::string one_layout =
      "rollout --model " + model.string() + " --trajectories 1 --threads 1 --seed 1000 --json";
  const CommandResult plain = Glimpse(one_layout), medoid = Glimpse(one_layout + " --samples 3");
  ASSERT_EQ(plain.status, 0) << plain.err;
  ASSERT_EQ(medoid.status, 0) << medoid.err;
  const auto p = nlohmann::json::parse(plain.out), m = nlohmann::json::parse(medoid.out);
  EXPECT_EQ(p["samples"], 1);
  EXPECT_FALSE(p.contains("consensus"));
  EXPECT_EQ(m["samples"], 3);
  EXPECT_EQ(m["consensus"], "medoid");
  EXPECT_NE(p["frechet_normalized"]["per_trajectory"], m["frechet_normalized"]["per_trajectory"]);
  // An ensemble: the model twice is the model alone with as many samples; each file is
  // named in the JSON, and a decision needs a sample per model.
  const CommandResult twice = Glimpse(one_layout + " --samples 3 --model " + model.string());
  ASSERT_EQ(twice.status, 0) << twice.err;
  const auto t = nlohmann::json::parse(twice.out);
  EXPECT_EQ(t["models"], nlohmann::json({model.string(), model.string()}));
  EXPECT_EQ(m["models"], nlohmann::json({model.string()}));
  EXPECT_EQ(t["frechet_normalized"]["per_trajectory"], m["frechet_normalized"]["per_trajectory"]);
  ExpectOneLineError(Glimpse(one_layout + " --model " + model.string()),
                     "samples = 1 for an ensemble of 2 models");
  ExpectOneLineError(
      Glimpse(one_layout + " --samples 2 --model " + (dir_ / "missing.gdp").string()),
      "missing.gdp");
  // Half-precision weights: recorded, and refused by a wrong name.
  EXPECT_EQ(p["weights"], "float");
  const CommandResult half = Glimpse(one_layout + " --weights half");
  ASSERT_EQ(half.status, 0) << half.err;
  EXPECT_EQ(nlohmann::json::parse(half.out)["weights"], "half");
  ExpectOneLineError(Glimpse("rollout --model " + model.string() + " --weights double"),
                     "weight precision 'double'");
}

TEST_F(CliTest, TrainPolicyRefusesMissingAndEmptyDatasets) {
  const fs::path model = dir_ / "never.gdp";
  ExpectOneLineError(Glimpse("train-policy --data " + (dir_ / "nodata").string() + " --out " +
                             model.string()),
                     "nodata");
  const fs::path empty = dir_ / "empty";
  WriteStandingStill(empty, 1, 1);
  ExpectOneLineError(Glimpse("train-policy --data " + empty.string() + " --out " + model.string()),
                     "trajectory 0 has 1 states");
  EXPECT_FALSE(fs::exists(model));
}

// A bad trainer option is refused before the data is read: here the data does not
// exist, so an error about the data would mean the option was checked after it.
TEST_F(CliTest, TrainPolicyChecksItsOptionsBeforeReadingTheData) {
  const fs::path model = dir_ / "never.gdp";
  ExpectOneLineError(Glimpse("train-policy --data " + (dir_ / "nodata").string() + " --out " +
                             model.string() + " --blas-threads -1"),
                     "blas_threads = -1; must be >= 0");
  ExpectOneLineError(Glimpse("train-policy --data " + (dir_ / "nodata").string() + " --out " +
                             model.string() + " --steps 0"),
                     "steps = 0; must be >= 1");
  ExpectOneLineError(Glimpse("train-policy --data " + (dir_ / "nodata").string() + " --out " +
                             model.string() + " --threads -1"),
                     "threads = -1; must be in [0, 1024]");
  for (const auto& [dims, why] : {std::pair{"16,abc", "'abc' is not an integer"},
                                  std::pair{"16x,32", "'16x' is not an integer"},
                                  std::pair{"99999999999", "'99999999999' is out of range"}})
    ExpectOneLineError(Glimpse("train-policy --data " + (dir_ / "nodata").string() + " --out " +
                               model.string() + " --down-dims " + dims),
                       std::string("--down-dims '") + dims + "': " + why);
  EXPECT_FALSE(fs::exists(model));
  // The model and the checkpoint go where they can be written, or nothing is trained:
  // the refusal comes before the data is read (nodata is not named).
  const fs::path missing = dir_ / "no_such_folder";
  ExpectOneLineError(Glimpse("train-policy --data " + (dir_ / "nodata").string() + " --out " +
                             (missing / "m.gdp").string()),
                     missing.string() + " does not exist");
  ExpectOneLineError(Glimpse("train-policy --data " + (dir_ / "nodata").string() + " --out " +
                             model.string() + " --checkpoint " + (missing / "c.ckpt").string()),
                     missing.string() + " does not exist");
  EXPECT_FALSE(fs::exists(missing));
}

// train-policy caps LibTorch's kernels at AVX2 by default, so that AVX-512 machines
// train the AVX2 machines' model, and says which kernels it ran on, in its summary and
// in the model file; --kernels native leaves each library its own choice (and its
// checkpoint does not resume under the cap); the cap never widens a user's
// ATEN_CPU_CAPABILITY; another name is refused before the data is read.
TEST_F(CliTest, TrainPolicyCapsAndRecordsItsKernels) {
  const fs::path model = dir_ / "kernels.gdp";
  const std::string train = "train-policy --data " + Data().string() + " --out " +
                            model.string() +
                            " --steps 2 --down-dims 16,32 --frame-step 8 --threads 1 --json --force";
  const CommandResult capped = Glimpse(train);
  ASSERT_EQ(capped.status, 0) << capped.err;
  const nlohmann::json kernels = nlohmann::json::parse(capped.out)["kernels"];
  EXPECT_THAT(kernels["aten"].get<std::string>(), ::testing::AnyOf("avx2", "default"));
  EXPECT_THAT(kernels["onednn"].get<std::string>(),
              ::testing::AnyOf("avx2", "avx", "sse41", "none"));
  EXPECT_FALSE(kernels["openblas"].get<std::string>().empty());
  EXPECT_EQ(nlohmann::json::parse(ReadDiffusionModel(model.string()).training_json)["kernels"],
            kernels);
  EXPECT_THAT(capped.err, HasSubstr("train-policy: kernels {"));

  const CommandResult native = Glimpse(train + " --kernels native");
  ASSERT_EQ(native.status, 0) << native.err;
  const nlohmann::json own = nlohmann::json::parse(native.out)["kernels"];
  __builtin_cpu_init();
  if (__builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512bw") &&
      __builtin_cpu_supports("avx512dq") && __builtin_cpu_supports("avx512vl") &&
      own["onednn"] != "none") {
    // Left to itself, oneDNN takes its AVX-512 kernels on such a CPU: the cap above did work.
    EXPECT_THAT(own["onednn"].get<std::string>(), HasSubstr("wider than avx2"));
    // Its checkpoint does not continue under the cap: other kernels, other bits.
    // Refused before the data is read, in one line.
    ExpectOneLineError(Glimpse(train + " --resume"),
                       "kernels.gdp.ckpt: cannot resume: made with the kernels");
  }
  // The cap never widens what the user asked ATen for.
  setenv("ATEN_CPU_CAPABILITY", "default", 1);
  const CommandResult narrow = Glimpse(train);
  unsetenv("ATEN_CPU_CAPABILITY");
  ASSERT_EQ(narrow.status, 0) << narrow.err;
  EXPECT_EQ(nlohmann::json::parse(narrow.out)["kernels"]["aten"], "default");

  // OpenBLAS chooses its core when it loads, so the cap cannot; train-policy says so
  // when the core is not one that gives the AVX2 machines' bits (Nehalem runs anywhere).
  setenv("OPENBLAS_CORETYPE", "Nehalem", 1);
  const CommandResult old_core = Glimpse(train);
  unsetenv("OPENBLAS_CORETYPE");
  ASSERT_EQ(old_core.status, 0) << old_core.err;
  if (nlohmann::json::parse(old_core.out)["kernels"]["openblas"] != "none") {
    EXPECT_EQ(nlohmann::json::parse(old_core.out)["kernels"]["openblas"], "Nehalem");
    EXPECT_THAT(old_core.err, HasSubstr("OpenBLAS runs its Nehalem kernels here"));
    if (kernels["openblas"] == "Haswell" || kernels["openblas"] == "Zen") {
      EXPECT_THAT(capped.err, ::testing::Not(HasSubstr("OpenBLAS runs its")));
    }
  }

  const fs::path never = dir_ / "never.gdp";
  ExpectOneLineError(Glimpse("train-policy --data " + (dir_ / "nodata").string() + " --out " +
                             never.string() + " --kernels avx512"),
                     "--kernels is 'avx512'; must be native or avx2");
  EXPECT_FALSE(fs::exists(never));
}

}  // namespace
}  // namespace glimpse::cli_test
