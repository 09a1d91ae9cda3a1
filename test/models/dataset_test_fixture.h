// The fixture of the dataset reader's tests (dataset_io_test.cc, dataset_checks_test.cc):
// a small simulated dataset with every obstacle kind, a scratch folder, and helpers that
// edit one file of a written dataset and return the error ReadDataset then gives.
#pragma once

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <functional>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "models/dataset_io.h"
#include "test/inference/small_paper_dataset.h"
#include "test/scratch_directory.h"

namespace glimpse::dataset_test {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

inline std::string ReadFile(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

inline void WriteFile(const fs::path& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out << text;
}

// Replaces line `line` (1-based, the header is line 1) of a text file.
inline void ReplaceLine(const fs::path& path, int line, const std::string& replacement) {
  std::istringstream in(ReadFile(path));
  std::string out, text;
  for (int i = 1; std::getline(in, text); ++i) out += (i == line ? replacement : text) + "\n";
  WriteFile(path, out);
}

// Field `field` (0-based) of line `line` of a CSV file.
inline std::vector<std::string> Fields(const fs::path& path, int line) {
  std::istringstream in(ReadFile(path));
  std::string text;
  for (int i = 1; i <= line; ++i) std::getline(in, text);
  std::vector<std::string> fields;
  std::stringstream s(text);
  for (std::string f; std::getline(s, f, ',');) fields.push_back(f);
  return fields;
}

inline std::string Join(const std::vector<std::string>& fields) {
  std::string out;
  for (const auto& f : fields) out += (out.empty() ? "" : ",") + f;
  return out;
}

// A small simulated dataset, plus one obstacle of each moving kind so that every
// column and tracks.csv take part in the round trip.
inline const Dataset& SmallDataset() {
  static const Dataset data = [] {
    ActionNoise noise;
    noise.sigma = {0.02, 0.002, 0.0};
    Dataset d = testing::SimulateSmallPaperDataset({.r_obs = 55.0, .theta_obs = 0.392,
                                                    .p_obs = 0.75, .trajectories = 3,
                                                    .max_steps = 300, .seed = 11,
                                                    .noise = noise});
    World& w = d.trajectories[1].world;
    w.obstacles.push_back(Obstacle::ConstantVelocity(Vec2(200.1, 300.3), Vec2(0.31, -0.17),
                                                     7.5, w.bounds));
    w.obstacles.push_back(Obstacle::Replayed({Vec2(1.0 / 3.0, 2.0), Vec2(4.0, 5.0 / 7.0)},
                                             2.5, 12.0));
    return d;
  }();
  return data;
}

class DatasetIoTest : public ::testing::Test {
 protected:
  // The error message of ReadDataset(dir), or "(no error)".
  static std::string ReadError(const std::string& dir) {
    try {
      ReadDataset(dir);
    } catch (const DatasetError& e) {
      return e.what();
    }
    return "(no error)";
  }

  // Entries of root_ left by an interrupted write.
  std::vector<std::string> Leftovers() const {
    std::vector<std::string> out;
    for (const auto& e : fs::directory_iterator(root_)) {
      const std::string name = e.path().filename().string();
      if (name.find(".tmp-") != std::string::npos || name.find(".old-") != std::string::npos)
        out.push_back(name);
    }
    return out;
  }

  // The error ReadDataset gives for a written dataset whose `file` has `value` in field
  // `field` of line `line`.
  std::string ErrorWithField(const std::string& file, int line, size_t field,
                             const std::string& value) {
    WriteDataset(SmallDataset(), dir_, /*overwrite=*/true);
    const fs::path csv = dir_ + "/" + file;
    auto fields = Fields(csv, line);
    fields[field] = value;
    ReplaceLine(csv, line, Join(fields));
    return ReadError(dir_);
  }

  testing::ScratchDirectory scratch_{"glimpse_dataset_io"};
  const fs::path root_ = scratch_.path();
  const std::string dir_ = (root_ / "dataset").string();
};

inline void ExpectSameDataset(const Dataset& a, const Dataset& b) {
  EXPECT_EQ(a.info.scenario, b.info.scenario);
  EXPECT_EQ(a.info.seed, b.info.seed);
  EXPECT_EQ(a.info.h, b.info.h);
  EXPECT_EQ(a.info.max_steps, b.info.max_steps);
  EXPECT_EQ(a.info.dynamics, b.info.dynamics);
  EXPECT_EQ(a.info.observation_space, b.info.observation_space);
  EXPECT_EQ(a.info.policy, b.info.policy);
  EXPECT_EQ(a.info.truth, b.info.truth);
  EXPECT_EQ(a.info.noise.sigma, b.info.noise.sigma);
  EXPECT_EQ(a.info.noise.lapse, b.info.noise.lapse);
  EXPECT_EQ(a.info.noise.lapse_lower, b.info.noise.lapse_lower);
  EXPECT_EQ(a.info.noise.lapse_upper, b.info.noise.lapse_upper);
  ASSERT_EQ(a.trajectories.size(), b.trajectories.size());
  for (size_t t = 0; t < a.trajectories.size(); ++t) {
    const Trajectory &ta = a.trajectories[t], &tb = b.trajectories[t];
    EXPECT_EQ(ta.world.bounds.min, tb.world.bounds.min);
    EXPECT_EQ(ta.world.bounds.max, tb.world.bounds.max);
    EXPECT_EQ(ta.world.start.position, tb.world.start.position);
    EXPECT_EQ(ta.world.start.phi, tb.world.start.phi);
    EXPECT_EQ(ta.world.goal, tb.world.goal);
    EXPECT_EQ(ta.world.goal_tolerance, tb.world.goal_tolerance);
    ASSERT_EQ(ta.states.size(), tb.states.size()) << "trajectory " << t;
    for (size_t k = 0; k < ta.states.size(); ++k) {
      // Bit-for-bit: EXPECT_EQ on doubles, no tolerance.
      ASSERT_EQ(ta.states[k].position.x(), tb.states[k].position.x()) << t << ":" << k;
      ASSERT_EQ(ta.states[k].position.y(), tb.states[k].position.y()) << t << ":" << k;
      ASSERT_EQ(ta.states[k].phi, tb.states[k].phi) << t << ":" << k;
      ASSERT_EQ(ta.states[k].psi, tb.states[k].psi) << t << ":" << k;
    }
    ASSERT_EQ(ta.world.obstacles.size(), tb.world.obstacles.size()) << "trajectory " << t;
    for (size_t k = 0; k < ta.world.obstacles.size(); ++k) {
      const Obstacle &oa = ta.world.obstacles[k], &ob = tb.world.obstacles[k];
      EXPECT_EQ(oa.motion(), ob.motion()) << t << ":" << k;
      EXPECT_EQ(oa.initial_centre(), ob.initial_centre()) << t << ":" << k;
      EXPECT_EQ(oa.radius(), ob.radius()) << t << ":" << k;
      EXPECT_EQ(oa.velocity(), ob.velocity()) << t << ":" << k;
      EXPECT_EQ(oa.track(), ob.track()) << t << ":" << k;
      if (oa.motion() == Obstacle::Motion::kReplayed) {
        EXPECT_EQ(oa.frame_dt(), ob.frame_dt());
      }
      for (double time : {0.0, 17.0, 123.5, 1000.0})
        EXPECT_EQ(oa.CentreAt(time), ob.CentreAt(time)) << t << ":" << k << " at " << time;
    }
  }
}

// meta.json of the folder, edited by `change`.
inline void EditMeta(const std::string& dir, const std::function<void(nlohmann::json&)>& change) {
  nlohmann::json meta = nlohmann::json::parse(ReadFile(dir + "/meta.json"));
  change(meta);
  WriteFile(dir + "/meta.json", meta.dump(2));
}

}  // namespace glimpse::dataset_test
