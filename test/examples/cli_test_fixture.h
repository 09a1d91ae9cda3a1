// The fixture of the command-line tests (cli_test.cc, cli_policy_test.cc): runs
// build/glimpse with arguments in a temporary folder that holds a small simulated
// dataset, and checks the one-line errors bad input must give.
#pragma once

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "models/dataset_io.h"

namespace glimpse::cli_test {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

struct CommandResult {
  int status = 0;
  std::string out, err;
};

inline std::string Slurp(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

class CliTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = fs::temp_directory_path() / ("glimpse_cli_test_" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    const CommandResult r = Glimpse("simulate --r-obs 50 --theta-obs 0.5 --p-obs 0.8 --trajectories 3 "
                          "--seed 4 --out " + Data().string());
    ASSERT_EQ(r.status, 0) << r.err;
  }
  static void TearDownTestSuite() { fs::remove_all(dir_); }

  static fs::path Data() { return dir_ / "data"; }
  // A dataset folder (replacing `path`) of `trajectories` that stand at the origin for
  // `states` states, far from their goal.
  static void WriteStandingStill(const fs::path& path, int trajectories, int states) {
    fs::remove_all(path);
    Dataset d;
    d.info.truth = {{"r_obs", 50.0}, {"theta_obs", 0.5}, {"p_obs", 1.0}};
    d.trajectories.resize(trajectories);
    for (Trajectory& t : d.trajectories) {
      t.world.goal = Vec2(600, 400);
      t.states.resize(states);
    }
    WriteDataset(d, path.string(), false);
  }

  static CommandResult Glimpse(const std::string& args) {
    const fs::path out = dir_ / "stdout", err = dir_ / "stderr";
    const std::string cmd = std::string(GLIMPSE_CLI) + " " + args + " >" + out.string() +
                            " 2>" + err.string();
    CommandResult r;
    const int raw = std::system(cmd.c_str());
    r.status = WIFEXITED(raw) ? WEXITSTATUS(raw) : -1;
    r.out = Slurp(out);
    r.err = Slurp(err);
    return r;
  }

  // A copy of the good dataset with `file` replaced by `contents`.
  static fs::path Corrupted(const std::string& name, const std::string& file,
                            const std::string& contents) {
    const fs::path copy = dir_ / name;
    fs::remove_all(copy);
    fs::copy(Data(), copy, fs::copy_options::recursive);
    std::ofstream(copy / file, std::ios::trunc) << contents;
    return copy;
  }

  static void ExpectOneLineError(const CommandResult& r, const std::string& needle) {
    EXPECT_NE(r.status, 0);
    EXPECT_THAT(r.err, HasSubstr(needle));
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    EXPECT_TRUE(r.out.empty()) << r.out;
  }

  static inline fs::path dir_;
};

}  // namespace glimpse::cli_test
