// End-to-end tests of build/glimpse: each command on good input, and each kind of bad
// input giving a one-line error that names the file or field, a non-zero exit, and no
// partial output. The diffusion-policy commands are in cli_policy_test.cc.
#include <cstdio>
#include <nlohmann/json.hpp>
#include <utility>

#include "test/examples/cli_test_fixture.h"

namespace glimpse::cli_test {
namespace {

TEST_F(CliTest, EveryCommandHasHelp) {
  for (const char* c : {"simulate", "estimate", "evaluate", "demo", "train-policy", "rollout"}) {
    const CommandResult r = Glimpse(std::string(c) + " --help");
    EXPECT_EQ(r.status, 0) << c;
    EXPECT_THAT(r.out, HasSubstr("--")) << c;
  }
}

// The README's main job, smaller: the table's estimates near the scenario's truth (55,
// 0.392), each error the printed estimate's own, and a finite Frechet line.
TEST_F(CliTest, DemoPrintsATableOfTruthEstimateAndError) {
  const CommandResult r = Glimpse("demo --trajectories 30 --threads 1");
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("scenario paper-obs-1: 30 trajectories"));
  EXPECT_THAT(r.out, HasSubstr("| parameter | truth | estimate | error |"));
  for (const auto& [name, truth] : {std::pair{"r_obs", 55.0}, std::pair{"theta_obs", 0.392}}) {
    const size_t at = r.out.find(std::string("| ") + name + " |");
    ASSERT_NE(at, std::string::npos) << name << "\n" << r.out;
    double printed_truth = 0, estimate = 0, error = 0;
    ASSERT_EQ(std::sscanf(r.out.c_str() + at, "| %*s | %lf | %lf | %lf%%", &printed_truth,
                          &estimate, &error),
              3)
        << r.out;
    EXPECT_EQ(printed_truth, truth) << name;
    EXPECT_NEAR(estimate, truth, 0.01 * truth) << name;  // 30 trajectories pin it to ~0.1%
    EXPECT_NEAR(error, 100.0 * (estimate - truth) / truth, 1e-3) << name;
  }
  double mean = -1, std_dev = -1;
  const size_t line = r.out.find("normalised Frechet distance: ");
  ASSERT_NE(line, std::string::npos) << r.out;
  ASSERT_EQ(std::sscanf(r.out.c_str() + line, "normalised Frechet distance: %lf +/- %lf", &mean,
                        &std_dev),
            2);
  EXPECT_GT(mean, 0.0);  // fresh detection draws: not the data itself
  EXPECT_LT(mean, 20.0);
  EXPECT_GE(std_dev, 0.0);
  EXPECT_THAT(r.out, HasSubstr("(paper: 2.80"));
}

TEST_F(CliTest, SimulateWritesAReadableDataset) {
  const auto meta = nlohmann::json::parse(Slurp(Data() / "meta.json"));
  EXPECT_EQ(meta["trajectories"], 3);
  EXPECT_DOUBLE_EQ(meta["truth"]["r_obs"].get<double>(), 50.0);
  EXPECT_EQ(meta["seed"], 4);
  EXPECT_TRUE(fs::exists(Data() / "trajectories.csv"));
  EXPECT_TRUE(fs::exists(Data() / "obstacles.csv"));
}

TEST_F(CliTest, SimulateRefusesToOverwriteWithoutForce) {
  const std::string before = Slurp(Data() / "trajectories.csv");
  const CommandResult r = Glimpse("simulate --scenario paper-obs-1 --trajectories 1 --out " + Data().string());
  ExpectOneLineError(r, "already exists");
  EXPECT_EQ(Slurp(Data() / "trajectories.csv"), before);
}

TEST_F(CliTest, SimulateRejectsBadParametersWithoutOutput) {
  const fs::path out = dir_ / "never";
  ExpectOneLineError(Glimpse("simulate --scenario nope --out " + out.string()),
                     "unknown scenario 'nope'");
  ExpectOneLineError(
      Glimpse("simulate --r-obs -5 --theta-obs 0.3 --p-obs 0.5 --out " + out.string()), "r_obs");
  ExpectOneLineError(
      Glimpse("simulate --r-obs nan --theta-obs 0.3 --p-obs 0.5 --out " + out.string()), "r_obs");
  ExpectOneLineError(
      Glimpse("simulate --r-obs 50 --theta-obs 0.3 --p-obs 1.5 --out " + out.string()), "p_obs");
  ExpectOneLineError(
      Glimpse("simulate --r-obs 50 --theta-obs 4 --p-obs 0.5 --out " + out.string()),
      "theta_obs");
  ExpectOneLineError(Glimpse("simulate --scenario paper-obs-1 --trajectories 0 --out " +
                             out.string()),
                     "--trajectories");
  EXPECT_FALSE(fs::exists(out));
  for (const auto& e : fs::directory_iterator(dir_))
    EXPECT_THAT(e.path().filename().string(), ::testing::Not(HasSubstr(".tmp-")));
}

TEST_F(CliTest, EstimatePrintsJsonAndEvaluateReadsIt) {
  const fs::path fit = dir_ / "fit.json";
  fs::remove(fit);
  const CommandResult r = Glimpse("estimate --data " + Data().string() +
                        " --estimator cem --params r_obs,theta_obs --seed 2 --json "
                        "--max-evaluations 300 --out " + fit.string());
  ASSERT_EQ(r.status, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_TRUE(j["estimate"].contains("r_obs"));
  EXPECT_TRUE(j["estimate"].contains("theta_obs"));
  EXPECT_FALSE(j["estimate"].contains("p_obs"));
  EXPECT_TRUE(j["log_likelihood"].is_number());
  EXPECT_LE(j["evaluations"].get<int>(), 300);
  EXPECT_GT(j["wall_seconds"].get<double>(), 0.0);
  // The whole fit's wall time covers its stages, each measured.
  const double setup = j["setup_seconds"], estimator = j["estimator_seconds"],
               uncertainty = j["uncertainty_seconds"];
  EXPECT_GT(setup, 0.0);
  EXPECT_GT(estimator, 0.0);
  EXPECT_GT(uncertainty, 0.0);
  EXPECT_GE(j["wall_seconds"].get<double>(), setup + estimator + uncertainty);
  EXPECT_EQ(nlohmann::json::parse(Slurp(fit)), j);

  const CommandResult again = Glimpse("estimate --data " + Data().string() + " --out " + fit.string());
  ExpectOneLineError(again, "already exists");

  const CommandResult e = Glimpse("evaluate --data " + Data().string() + " --estimate " + fit.string() +
                        " --json");
  ASSERT_EQ(e.status, 0) << e.err;
  const auto ej = nlohmann::json::parse(e.out);
  EXPECT_GE(ej["frechet_normalized"]["mean"].get<double>(), 0.0);
  EXPECT_GE(ej["frechet_normalized"]["std"].get<double>(), 0.0);
}

TEST_F(CliTest, EstimateNamesTheBadFileAndField) {
  ExpectOneLineError(Glimpse("estimate --data " + (dir_ / "missing").string()),
                     "no such dataset folder");
  const std::string good = Slurp(Data() / "trajectories.csv");
  const auto not_number = Corrupted("bad_x", "trajectories.csv", good.substr(0, good.find('\n') + 1) +
                                                                     "0,0,abc,1,0,0\n");
  ExpectOneLineError(Glimpse("estimate --data " + not_number.string()), "field 'x'");
  const auto nan = Corrupted("nan", "trajectories.csv",
                             good.substr(0, good.find('\n') + 1) + "0,0,nan,1,0,0\n");
  ExpectOneLineError(Glimpse("estimate --data " + nan.string()), "not finite");
  const auto truncated = Corrupted("truncated", "trajectories.csv", good.substr(0, good.size() - 5));
  ExpectOneLineError(Glimpse("estimate --data " + truncated.string()), "truncated");
  const auto malformed = Corrupted("malformed", "meta.json", "{\"format\": ");
  ExpectOneLineError(Glimpse("estimate --data " + malformed.string()), "meta.json");
  // The header and the first state only.
  const auto one_state = Corrupted("one_state", "trajectories.csv",
                                   good.substr(0, good.find('\n', good.find('\n') + 1) + 1));
  ExpectOneLineError(Glimpse("estimate --data " + one_state.string()), "needs at least 2");
}

TEST_F(CliTest, EstimateRejectsUnknownNames) {
  ExpectOneLineError(Glimpse("estimate --data " + Data().string() + " --estimator bogus"),
                     "unknown estimator 'bogus'");
  ExpectOneLineError(Glimpse("estimate --data " + Data().string() + " --params r_obs,bogus"),
                     "unknown parameter 'bogus'");
  ExpectOneLineError(Glimpse("estimate --data " + Data().string() + " --max-evaluations 0"),
                     "max_evaluations");
}

TEST_F(CliTest, EstimateRejectsBadBoundsStartsAndMissingTruth) {
  const std::string data = " --data " + Data().string();
  ExpectOneLineError(Glimpse("estimate" + data + " --bounds r_obs=50:20"),
                     "bounds for r_obs are [50, 20]");
  ExpectOneLineError(Glimpse("estimate" + data + " --bounds r_obs=20:40 --start r_obs=50"),
                     "start r_obs = 50 is outside its bounds [20, 40]");
  ExpectOneLineError(Glimpse("estimate" + data + " --bounds bogus=1:2"), "unknown parameter 'bogus'");
  ExpectOneLineError(Glimpse("estimate" + data + " --bounds r_obs=a:3"), "needs finite numbers");
  // p_obs is not estimated by default: its bounds would have been ignored silently.
  ExpectOneLineError(Glimpse("estimate" + data + " --bounds p_obs=0.2:0.3"),
                     "bounds given for 'p_obs', which is not being estimated");
  auto meta = nlohmann::json::parse(Slurp(Data() / "meta.json"));
  meta["truth"].erase("p_obs");
  const auto no_truth = Corrupted("no_truth", "meta.json", meta.dump());
  ExpectOneLineError(Glimpse("estimate --data " + no_truth.string() + " --params r_obs,theta_obs"),
                     "no_truth/meta.json: field 'truth.p_obs' is missing");
  // Bounds where the model is not defined fail before the estimator draws a point there.
  ExpectOneLineError(Glimpse("estimate" + data + " --estimator profile --bounds r_obs=-10:90"),
                     "bounds for r_obs are [-10, 90], outside the model: r_obs = -10");
  ExpectOneLineError(Glimpse("estimate" + data + " --params p_obs --bounds p_obs=0.5:1.5"),
                     "bounds for p_obs are [0.5, 1.5], outside the model");
}

TEST_F(CliTest, EstimateAndEvaluateRefuseDataOfAnotherModelNamingTheField) {
  const auto meta = nlohmann::json::parse(Slurp(Data() / "meta.json"));
  const fs::path estimate = dir_ / "truth_estimate.json";
  std::ofstream(estimate) << R"({"estimate": {"r_obs": 50}})";
  const struct {
    const char* name;
    const char* field;
    nlohmann::json value;
    const char* needle;
  } cases[] = {
      {"sphere", "observation_space", "sphere", "field 'observation_space' is 'sphere'"},
      {"learned", "policy", "diffusion", "field 'policy' is 'diffusion'"},
      {"p_over_1", "truth", {{"r_obs", 50.0}, {"theta_obs", 0.5}, {"p_obs", 1.7}},
       "field 'truth': p_obs = 1.7"},
      // A misspelt name was ignored, and its parameter taken as unknown.
      {"misspelt", "truth", {{"r_obs", 50.0}, {"theta_obs", 0.5}, {"p_ob", 0.7}},
       "field 'truth.p_ob' is not a parameter of this command's model"},
  };
  for (const auto& c : cases) {
    auto edited = meta;
    edited[c.field] = c.value;
    const fs::path data = Corrupted(c.name, "meta.json", edited.dump());
    const std::string where = data.string() + "/meta.json: ";
    ExpectOneLineError(Glimpse("estimate --data " + data.string()), where + c.needle);
    ExpectOneLineError(
        Glimpse("evaluate --data " + data.string() + " --estimate " + estimate.string()),
        where + c.needle);
  }
}

TEST_F(CliTest, EvaluateNamesTheEstimateFileForAValueOutsideTheModel) {
  const fs::path negative = dir_ / "negative_estimate.json";
  std::ofstream(negative) << R"({"estimate": {"r_obs": -5}})";
  ExpectOneLineError(
      Glimpse("evaluate --data " + Data().string() + " --estimate " + negative.string()),
      negative.string() + ": field 'estimate' (with the dataset's truth): r_obs = -5");
  // A folder given as the estimate once surfaced as a stream error naming no file.
  ExpectOneLineError(
      Glimpse("evaluate --data " + Data().string() + " --estimate " + Data().string()),
      Data().string() + ": is a folder, not an estimate file");
}

TEST_F(CliTest, OutputsThatCannotBeWrittenAreRefusedBeforeTheWork) {
  // One line each: no progress line came before the refusal, so no work was done.
  const fs::path missing = dir_ / "no_such_folder";
  ExpectOneLineError(Glimpse("simulate --scenario paper-obs-1 --trajectories 1 --out " +
                             (missing / "ds").string()),
                     missing.string() + " does not exist");
  ExpectOneLineError(Glimpse("estimate --data " + Data().string() + " --out " +
                             (missing / "fit.json").string()),
                     missing.string() + " does not exist");
  ExpectOneLineError(Glimpse("estimate --data " + Data().string() + " --force --out " +
                             Data().string()),
                     "is a folder; refusing to replace it");
  EXPECT_FALSE(fs::exists(missing));
  // A folder of the user's own is never replaced, and --force is refused before the
  // simulation, not after it.
  const fs::path user = dir_ / "users_folder";
  fs::create_directories(user);
  std::ofstream(user / "notes.txt") << "mine";
  ExpectOneLineError(Glimpse("simulate --scenario paper-obs-1 --trajectories 1 --force --out " +
                             user.string()),
                     "is not a glimpse output");
  // rollout refuses it before it reads the model (there is none here).
  ExpectOneLineError(Glimpse("rollout --model " + (dir_ / "no_model.gdp").string() +
                             " --trajectories 1 --force --out " + user.string()),
                     "is not a glimpse output");
  EXPECT_EQ(Slurp(user / "notes.txt"), "mine");
  // Nor is a file of the user's, nor a dataset's own meta.json, replaced by a result.
  ExpectOneLineError(Glimpse("estimate --data " + Data().string() + " --force --out " +
                             (user / "notes.txt").string()),
                     "is not a glimpse output of this kind");
  EXPECT_EQ(Slurp(user / "notes.txt"), "mine");
  ExpectOneLineError(Glimpse("estimate --data " + Data().string() + " --force --out " +
                             (Data() / "meta.json").string()),
                     "is not a glimpse output of this kind");
}

TEST_F(CliTest, BadNoiseThreadsAndUnparsableFlagsGiveOneLine) {
  const std::string out = " --out " + (dir_ / "never_noise").string();
  ExpectOneLineError(Glimpse("simulate --scenario paper-obs-1 --trajectories 1 --sigma-v nan" + out),
                     "--sigma-v = nan; must be finite and >= 0");
  ExpectOneLineError(
      Glimpse("simulate --scenario paper-obs-1 --trajectories 1 --sigma-omega inf" + out),
      "--sigma-omega = inf");
  // Finite but absurd: the paper's world is 800 units across; a turn noise above pi / 4
  // wraps past pi too often for the likelihood's unwrapped Gaussian.
  ExpectOneLineError(
      Glimpse("simulate --scenario paper-obs-1 --trajectories 1 --sigma-v 1e300" + out),
      "--sigma-v = 1e+300; must be <= 800");
  ExpectOneLineError(
      Glimpse("simulate --scenario paper-obs-1 --trajectories 1 --sigma-omega 0.8" + out),
      "--sigma-omega = 0.8; must be <= 0.785398");
  ExpectOneLineError(Glimpse("simulate --scenario paper-obs-1 --trajectories 1 --threads -2" + out),
                     "--threads = -2; must be in [0, 1024]");
  ExpectOneLineError(Glimpse("estimate --data " + Data().string() + " --threads -1"),
                     "--threads = -1");
  ExpectOneLineError(Glimpse("demo --threads -3"), "--threads = -3");
  // Seeds are unsigned: "-1" is refused, not taken as 2^64 - 1.
  ExpectOneLineError(Glimpse("simulate --scenario paper-obs-1 --trajectories 1 --seed -1" + out),
                     "--seed: '-1' must be >= 0");
  ExpectOneLineError(Glimpse("estimate --data " + Data().string() + " --bootstrap-seed -2"),
                     "--bootstrap-seed: '-2' must be >= 0");
  ExpectOneLineError(Glimpse("simulate --scenario paper-obs-1 --trajectories abc" + out),
                     "--trajectories");
  EXPECT_FALSE(fs::exists(dir_ / "never_noise"));
}

TEST_F(CliTest, EstimateReportsIntervalsAndCorrelation) {
  const CommandResult r = Glimpse("estimate --data " + Data().string() +
                                  " --estimator cem+profile --params r_obs,theta_obs,p_obs "
                                  "--max-evaluations 400 --json");
  ASSERT_EQ(r.status, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  for (const char* name : {"r_obs", "theta_obs", "p_obs"}) {
    const auto& interval = j["interval"][name];
    ASSERT_EQ(interval.size(), 2u) << name;
    EXPECT_LE(interval[0].get<double>(), j["estimate"][name].get<double>()) << name;
    EXPECT_GE(interval[1].get<double>(), j["estimate"][name].get<double>()) << name;
  }
  // Standard errors and correlation from the Hessian for the smooth p_obs; none for the
  // cone's thresholds, whose likelihood is a staircase (null, and the method says so).
  EXPECT_DOUBLE_EQ(j["correlation"]["p_obs"]["p_obs"].get<double>(), 1.0);
  EXPECT_GT(j["standard_error_hessian"]["p_obs"].get<double>(), 0.0);
  EXPECT_GT(j["standard_error_sandwich"]["p_obs"].get<double>(), 0.0);
  for (const char* name : {"r_obs", "theta_obs"}) {
    EXPECT_TRUE(j["standard_error_hessian"][name].is_null()) << name;
    EXPECT_TRUE(j["correlation"][name]["p_obs"].is_null()) << name;
  }
  EXPECT_THAT(j["interval_method"].get<std::string>(), HasSubstr("none for r_obs, theta_obs"));
  EXPECT_GE(j["profile_improvement"].get<double>(), 0.0);
}

// A budget too small for CEM to finish: the full profiles go on to a more likely
// point, and both outputs say so.
TEST_F(CliTest, EstimateReportsAnImprovementFoundByTheProfiles) {
  const std::string args = "estimate --data " + Data().string() +
                           " --estimator cem --params r_obs,theta_obs,p_obs --max-evaluations 64";
  const CommandResult r = Glimpse(args + " --json");
  ASSERT_EQ(r.status, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_GT(j["profile_improvement"].get<double>(), 0.0);
  EXPECT_THAT(j["message"].get<std::string>(), HasSubstr("profile intervals then found a point"));
  const CommandResult table = Glimpse(args);
  ASSERT_EQ(table.status, 0) << table.err;
  EXPECT_THAT(table.out, HasSubstr("the profile intervals found a point"));
}

TEST_F(CliTest, EvaluateRejectsABadEstimateFile) {
  const fs::path bad = dir_ / "bad_estimate.json";
  std::ofstream(bad) << R"({"estimate": {"r_obs": "wide"}})";
  ExpectOneLineError(Glimpse("evaluate --data " + Data().string() + " --estimate " + bad.string()),
                     "estimate.r_obs");
}

TEST_F(CliTest, EstimateBootstrapGivesIntervalsAroundTheEstimate) {
  const std::string args = "estimate --data " + Data().string() +
                           " --estimator cem+profile --params r_obs,theta_obs,p_obs "
                           "--max-evaluations 400 --threads 1 --bootstrap 20 --json";
  const CommandResult r = Glimpse(args);
  ASSERT_EQ(r.status, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  for (const char* name : {"r_obs", "theta_obs", "p_obs"}) {
    const auto& interval = j["bootstrap_interval"][name];
    ASSERT_EQ(interval.size(), 2u) << name;
    EXPECT_LE(interval[0].get<double>(), j["estimate"][name].get<double>()) << name;
    EXPECT_GE(interval[1].get<double>(), j["estimate"][name].get<double>()) << name;
    EXPECT_GE(j["bootstrap_standard_errors"][name].get<double>(), 0.0) << name;
    for (const char* other : {"r_obs", "theta_obs", "p_obs"}) {
      const auto& c = j["bootstrap_correlation"][name][other];
      if (c.is_null()) continue;  // a parameter no replicate moved
      EXPECT_LE(std::abs(c.get<double>()), 1.0 + 1e-12) << name << ", " << other;
      EXPECT_EQ(c, j["bootstrap_correlation"][other][name]);
    }
  }
  EXPECT_EQ(j["bootstrap"]["replicates"], 20);
  EXPECT_EQ(j["bootstrap"]["seed"], 1);
  // The same seed gives the same intervals on two threads.
  const CommandResult two = Glimpse(args.substr(0, args.find(" --threads")) +
                                    " --threads 2 --bootstrap 20 --json");
  ASSERT_EQ(two.status, 0) << two.err;
  EXPECT_EQ(nlohmann::json::parse(two.out)["bootstrap_interval"], j["bootstrap_interval"]);
  // Without --bootstrap the output has no bootstrap fields; a bad count is named.
  const CommandResult plain = Glimpse("estimate --data " + Data().string() +
                                      " --max-evaluations 200 --threads 1 --json");
  ASSERT_EQ(plain.status, 0) << plain.err;
  EXPECT_FALSE(nlohmann::json::parse(plain.out).contains("bootstrap_interval"));
  ExpectOneLineError(Glimpse("estimate --data " + Data().string() + " --bootstrap 1"),
                     "replicates = 1");
}

}  // namespace
}  // namespace glimpse::cli_test
