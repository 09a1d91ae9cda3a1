// Tests for models/dataset_io.h: a bit-exact write/read round trip, the reader's
// one-line error messages, and the writer's refusal to clobber folders.
#include "models/dataset_io.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "test/models/dataset_test_fixture.h"

namespace glimpse::dataset_test {
namespace {

TEST_F(DatasetIoTest, RoundTripIsBitExact) {
  const Dataset& data = SmallDataset();
  ASSERT_GT(data.num_steps(), 600u);  // three trajectories of up to 300 steps
  WriteDataset(data, dir_);
  EXPECT_TRUE(fs::exists(dir_ + "/tracks.csv"));
  ExpectSameDataset(data, ReadDataset(dir_));
  EXPECT_THAT(Leftovers(), ::testing::IsEmpty());
}

TEST_F(DatasetIoTest, MissingFolderIsNamed) {
  EXPECT_THAT(ReadError(dir_ + "/nowhere"), HasSubstr(dir_ + "/nowhere"));
}

TEST_F(DatasetIoTest, MissingMetaJsonIsNamed) {
  WriteDataset(SmallDataset(), dir_);
  fs::remove(dir_ + "/meta.json");
  EXPECT_THAT(ReadError(dir_), HasSubstr("meta.json"));
}

TEST_F(DatasetIoTest, MalformedJsonIsReported) {
  WriteDataset(SmallDataset(), dir_);
  WriteFile(dir_ + "/meta.json", "{\"format\": \"glimpse-dataset\", \"version\": ");
  const std::string error = ReadError(dir_);
  EXPECT_THAT(error, HasSubstr("meta.json"));
  EXPECT_THAT(error, HasSubstr("malformed JSON"));
}

TEST_F(DatasetIoTest, MissingMetaFieldIsNamed) {
  WriteDataset(SmallDataset(), dir_);
  std::string meta = ReadFile(dir_ + "/meta.json");
  const size_t at = meta.find("\"goal_tolerance\"");
  ASSERT_NE(at, std::string::npos);
  meta.replace(at, std::string("\"goal_tolerance\"").size(), "\"goal_tolerancX\"");
  WriteFile(dir_ + "/meta.json", meta);
  EXPECT_THAT(ReadError(dir_), HasSubstr("world.goal_tolerance"));
}

TEST_F(DatasetIoTest, NonNumericFieldNamesFileLineAndField) {
  const std::string error = ErrorWithField("trajectories.csv", 3, 2, "abc");  // x
  EXPECT_THAT(error, HasSubstr("trajectories.csv:3:"));
  EXPECT_THAT(error, HasSubstr("field 'x'"));
  EXPECT_THAT(error, HasSubstr("abc"));
}

TEST_F(DatasetIoTest, NanFieldIsRejected) {
  const std::string error = ErrorWithField("trajectories.csv", 5, 4, "nan");  // phi
  EXPECT_THAT(error, HasSubstr("trajectories.csv:5:"));
  EXPECT_THAT(error, HasSubstr("field 'phi'"));
  EXPECT_THAT(error, HasSubstr("not finite"));
}

TEST_F(DatasetIoTest, NonNumericObstacleFieldIsNamed) {
  const std::string error = ErrorWithField("obstacles.csv", 2, 5, "1e");  // radius
  EXPECT_THAT(error, HasSubstr("obstacles.csv:2:"));
  EXPECT_THAT(error, HasSubstr("field 'radius'"));
}

TEST_F(DatasetIoTest, UnknownObstacleMotionIsNamedWithTheChoices) {
  const std::string error = ErrorWithField("obstacles.csv", 2, 2, "spinning");  // motion
  EXPECT_THAT(error, HasSubstr("obstacles.csv:2:"));
  EXPECT_THAT(error, HasSubstr("field 'motion'"));
  EXPECT_THAT(error, HasSubstr("'spinning'; expected static, constant_velocity or replayed"));
}


// The columns as the format documents them, read by hand, not by ReadDataset (a swap
// of x and y, or of phi and psi, in both writer and reader would pass a round trip):
// a state whose sensor points away from its heading, and the bouncing obstacle.
TEST_F(DatasetIoTest, TheFilesHoldTheDocumentedColumns) {
  Dataset d = SmallDataset();
  AgentState& first = d.trajectories[0].states[0];
  first.psi = first.phi + 0.3;
  WriteDataset(d, dir_);
  EXPECT_EQ(Join(Fields(dir_ + "/trajectories.csv", 1)), "trajectory,step,x,y,phi,psi");
  const auto state = Fields(dir_ + "/trajectories.csv", 2);
  ASSERT_EQ(state.size(), 6u);
  EXPECT_EQ(state[0], "0");
  EXPECT_EQ(state[1], "0");
  EXPECT_EQ(std::stod(state[2]), first.position.x());
  EXPECT_EQ(std::stod(state[3]), first.position.y());
  EXPECT_EQ(std::stod(state[4]), first.phi);
  EXPECT_EQ(std::stod(state[5]), first.psi);
  const std::string text = ReadFile(dir_ + "/obstacles.csv");
  const size_t at = text.find(",constant_velocity,");
  ASSERT_NE(at, std::string::npos);
  const int line = 1 + static_cast<int>(std::count(text.begin(), text.begin() + at, '\n'));
  const auto cv = Fields(dir_ + "/obstacles.csv", line);
  ASSERT_EQ(cv.size(), 9u);  // trajectory,obstacle,motion,x,y,radius,vx,vy,frame_dt
  EXPECT_EQ(cv[0], "1");
  EXPECT_EQ(std::stod(cv[3]), 200.1);
  EXPECT_EQ(std::stod(cv[4]), 300.3);
  EXPECT_EQ(std::stod(cv[5]), 7.5);
  EXPECT_EQ(std::stod(cv[6]), 0.31);
  EXPECT_EQ(std::stod(cv[7]), -0.17);
}

TEST_F(DatasetIoTest, BouncingObstacleStartingOutsideTheBoundsIsRefused) {
  WriteDataset(SmallDataset(), dir_);
  const fs::path csv = dir_ + "/obstacles.csv";
  const std::string text = ReadFile(csv);
  const size_t at = text.find(",constant_velocity,");
  ASSERT_NE(at, std::string::npos);
  const int line = 1 + static_cast<int>(std::count(text.begin(), text.begin() + at, '\n'));
  auto fields = Fields(csv, line);
  fields[3] = "1000";  // x, in a world 640 wide: it would have been folded back to 280
  ReplaceLine(csv, line, Join(fields));
  const std::string error = ReadError(dir_);
  EXPECT_THAT(error, HasSubstr("obstacles.csv:" + std::to_string(line) + ":"));
  EXPECT_THAT(error, HasSubstr("field 'x'"));
  EXPECT_THAT(error, HasSubstr("must start inside world.bounds"));
}

TEST_F(DatasetIoTest, ATrajectoryCountTheFileCannotHoldIsRefusedBeforeAllocation) {
  WriteDataset(SmallDataset(), dir_);
  // 1e11 once ended in std::bad_alloc, naming neither file nor field.
  for (const double count : {1e11, 1e30}) {
    EditMeta(dir_, [&](nlohmann::json& m) { m["trajectories"] = count; });
    const std::string error = ReadError(dir_);
    EXPECT_THAT(error, HasSubstr("meta.json"));
    EXPECT_THAT(error, HasSubstr("field 'trajectories'"));
    EXPECT_THAT(error, HasSubstr("more than trajectories.csv"));
  }
}

TEST_F(DatasetIoTest, AStepOutsideTheRangeTheActionsSurviveIsRefused) {
  WriteDataset(SmallDataset(), dir_);
  // h = 1e-300 once read, and every log-likelihood came out -inf with no error.
  EditMeta(dir_, [](nlohmann::json& m) { m["h"] = 1e-300; });
  EXPECT_THAT(ReadError(dir_), HasSubstr("field 'h'"));
  EditMeta(dir_, [](nlohmann::json& m) { m["h"] = 1.0; });
  EXPECT_NO_THROW(ReadDataset(dir_));
}

TEST_F(DatasetIoTest, ATrackForAnObstacleThatIsNotReplayedIsRefused) {
  WriteDataset(SmallDataset(), dir_);
  std::string tracks = ReadFile(dir_ + "/tracks.csv");
  tracks += "0,0,0,1,2\n";  // obstacle 0 of trajectory 0 is static
  WriteFile(dir_ + "/tracks.csv", tracks);
  const std::string error = ReadError(dir_);
  EXPECT_THAT(error, HasSubstr("tracks.csv: a track for trajectory 0 obstacle 0"));
  EXPECT_THAT(error, HasSubstr("does not list as replayed"));
}

// The same where nothing at all is replayed (tracks.csv was then not even opened).
TEST_F(DatasetIoTest, TracksWithNothingReplayedAreRefused) {
  Dataset d = SmallDataset();
  for (Trajectory& t : d.trajectories)
    std::erase_if(t.world.obstacles,
                  [](const Obstacle& o) { return o.motion() == Obstacle::Motion::kReplayed; });
  WriteDataset(d, dir_);
  ASSERT_FALSE(fs::exists(dir_ + "/tracks.csv"));
  WriteFile(dir_ + "/tracks.csv", "trajectory,obstacle,frame,x,y\n0,0,0,1,1\n");
  EXPECT_THAT(ReadError(dir_), HasSubstr("tracks.csv: a track for trajectory 0 obstacle 0"));
  WriteFile(dir_ + "/tracks.csv", "trajectory,obstacle,frame,x,y\n");  // empty: harmless
  EXPECT_NO_THROW(ReadDataset(dir_));
}

TEST_F(DatasetIoTest, AFolderWhereMetaJsonShouldBeIsNamed) {
  WriteDataset(SmallDataset(), dir_);
  fs::remove(dir_ + "/meta.json");
  fs::create_directories(dir_ + "/meta.json");
  EXPECT_THAT(ReadError(dir_), HasSubstr("meta.json: is a folder, not a file"));
}

TEST_F(DatasetIoTest, NegativeGoalToleranceIsRejected) {
  WriteDataset(SmallDataset(), dir_);
  EditMeta(dir_, [](nlohmann::json& m) { m["world"]["goal_tolerance"] = -1.0; });
  const std::string error = ReadError(dir_);
  EXPECT_THAT(error, HasSubstr("meta.json"));
  EXPECT_THAT(error, HasSubstr("world.goal_tolerance"));
  EXPECT_THAT(error, HasSubstr("must be in [0, the world's diagonal 800]"));
  // A tolerance wider than the world would count every step as at the goal.
  EditMeta(dir_, [](nlohmann::json& m) { m["world"]["goal_tolerance"] = 1e308; });
  EXPECT_THAT(ReadError(dir_), HasSubstr("world.goal_tolerance"));
}

TEST_F(DatasetIoTest, InvertedWorldBoundsAreRejected) {
  WriteDataset(SmallDataset(), dir_);
  EditMeta(dir_, [](nlohmann::json& m) {
    auto& b = m["world"]["bounds"];
    std::swap(b[0], b[2]);  // min_x > max_x
  });
  const std::string error = ReadError(dir_);
  EXPECT_THAT(error, HasSubstr("world.bounds"));
  EXPECT_THAT(error, HasSubstr("min < max"));
}

TEST_F(DatasetIoTest, ANonFiniteStateIsNotWritten) {
  Dataset d = SmallDataset();
  d.trajectories[1].states[2].position.y() = std::numeric_limits<double>::infinity();
  try {
    WriteDataset(d, dir_);
    FAIL() << "WriteDataset wrote an infinite state";
  } catch (const DatasetError& e) {
    EXPECT_THAT(std::string(e.what()), HasSubstr(dir_ + ": trajectory 1 step 2"));
    EXPECT_THAT(std::string(e.what()), HasSubstr("non-finite"));
  }
  EXPECT_FALSE(fs::exists(dir_));
  EXPECT_THAT(Leftovers(), ::testing::IsEmpty());
}

TEST_F(DatasetIoTest, CheckDatasetOutputRefusesWhatWriteDatasetWould) {
  EXPECT_NO_THROW(CheckDatasetOutput(dir_, false));  // does not exist yet
  WriteDataset(SmallDataset(), dir_);
  EXPECT_THROW(CheckDatasetOutput(dir_, false), std::runtime_error);
  EXPECT_NO_THROW(CheckDatasetOutput(dir_, true));  // a dataset: ours to replace
  const std::string user = dir_ + "_user";
  fs::create_directories(user);
  try {
    CheckDatasetOutput(user, true);
    FAIL() << "a folder without meta.json would be replaced";
  } catch (const std::runtime_error& e) {
    EXPECT_THAT(std::string(e.what()), HasSubstr("is not a glimpse output"));
  }
  // A meta.json alone does not make a folder ours: it must say it is a dataset, and
  // the folder must hold nothing of the user's beside the dataset's own files.
  std::ofstream(user + "/meta.json") << "{}";
  EXPECT_THROW(CheckDatasetOutput(user, true), std::runtime_error);
  fs::remove_all(user);
  WriteDataset(SmallDataset(), dir_, /*overwrite=*/true);
  std::ofstream(dir_ + "/notes.txt") << "mine";
  EXPECT_THROW(CheckDatasetOutput(dir_, true), std::runtime_error);
  EXPECT_THROW(WriteDataset(SmallDataset(), dir_, /*overwrite=*/true), std::runtime_error);
  EXPECT_TRUE(fs::exists(dir_ + "/notes.txt"));
  fs::remove(dir_ + "/notes.txt");
  EXPECT_THROW(CheckDatasetOutput(dir_ + "_missing/ds", false), std::runtime_error);
}

TEST_F(DatasetIoTest, TruncatedFileIsReported) {
  WriteDataset(SmallDataset(), dir_);
  const fs::path csv = dir_ + "/trajectories.csv";
  std::string text = ReadFile(csv);
  ASSERT_EQ(text.back(), '\n');
  text.pop_back();
  WriteFile(csv, text);
  const std::string error = ReadError(dir_);
  EXPECT_THAT(error, HasSubstr("trajectories.csv"));
  EXPECT_THAT(error, HasSubstr("truncated"));
}

TEST_F(DatasetIoTest, TrajectoryWithOneStateIsRejected) {
  Dataset data = SmallDataset();
  data.trajectories[1].states.resize(1);
  WriteDataset(data, dir_);
  const std::string error = ReadError(dir_);
  EXPECT_THAT(error, HasSubstr("trajectory 1"));
  EXPECT_THAT(error, HasSubstr("needs at least 2"));
}

TEST_F(DatasetIoTest, WrongHeaderIsReported) {
  WriteDataset(SmallDataset(), dir_);
  const fs::path csv = dir_ + "/trajectories.csv";
  ReplaceLine(csv, 1, "trajectory,step,x,y,heading,psi");
  const std::string error = ReadError(dir_);
  EXPECT_THAT(error, HasSubstr("trajectories.csv:1:"));
  EXPECT_THAT(error, HasSubstr("header"));
  EXPECT_THAT(error, HasSubstr("trajectory,step,x,y,phi,psi"));
}

TEST_F(DatasetIoTest, RefusesToOverwriteWithoutPermissionAndLeavesTheFolderAlone) {
  WriteDataset(SmallDataset(), dir_);
  const std::string before = ReadFile(dir_ + "/trajectories.csv");
  Dataset other = SmallDataset();
  other.trajectories.resize(1);
  try {
    WriteDataset(other, dir_);
    FAIL() << "WriteDataset replaced an existing folder without overwrite";
  } catch (const std::runtime_error& e) {
    EXPECT_THAT(std::string(e.what()), HasSubstr(dir_));
    EXPECT_THAT(std::string(e.what()), HasSubstr("already exists"));
  }
  EXPECT_EQ(ReadFile(dir_ + "/trajectories.csv"), before);
  EXPECT_EQ(ReadDataset(dir_).trajectories.size(), SmallDataset().trajectories.size());
  EXPECT_THAT(Leftovers(), ::testing::IsEmpty());
}

TEST_F(DatasetIoTest, OverwriteReplacesTheDataset) {
  WriteDataset(SmallDataset(), dir_);
  Dataset other = SmallDataset();
  other.trajectories.resize(1);
  other.info.seed = 99;
  WriteDataset(other, dir_, /*overwrite=*/true);
  ExpectSameDataset(other, ReadDataset(dir_));
  // The old dataset had tracks.csv (a replayed obstacle in trajectory 1); the new does not.
  EXPECT_FALSE(fs::exists(dir_ + "/tracks.csv"));
  EXPECT_THAT(Leftovers(), ::testing::IsEmpty());
}

TEST_F(DatasetIoTest, RefusesToReplaceAFolderThatIsNotADataset) {
  fs::create_directories(dir_);
  WriteFile(dir_ + "/notes.txt", "precious");
  try {
    WriteDataset(SmallDataset(), dir_, /*overwrite=*/true);
    FAIL() << "WriteDataset replaced a folder that holds no dataset";
  } catch (const std::runtime_error& e) {
    EXPECT_THAT(std::string(e.what()), HasSubstr("not a glimpse"));
  }
  EXPECT_EQ(ReadFile(dir_ + "/notes.txt"), "precious");
  EXPECT_FALSE(fs::exists(dir_ + "/meta.json"));
  EXPECT_THAT(Leftovers(), ::testing::IsEmpty());
}

TEST_F(DatasetIoTest, FailedReplaceLeavesNoTemporaryFolderAndKeepsTheOldDataset) {
  WriteDataset(SmallDataset(), dir_);
  const std::string before = ReadFile(dir_ + "/trajectories.csv");
  // Block the rename of the old dataset out of the way: the writer moves it to
  // DIR.old-PID, and a non-empty folder of that name makes the rename fail.
  const fs::path blocker = dir_ + ".old-" + std::to_string(::getpid());
  fs::create_directories(blocker);
  WriteFile(blocker / "x", "x");
  Dataset other = SmallDataset();
  other.trajectories.resize(1);
  EXPECT_ANY_THROW(WriteDataset(other, dir_, /*overwrite=*/true));
  fs::remove_all(blocker);
  EXPECT_THAT(Leftovers(), ::testing::IsEmpty());
  EXPECT_EQ(ReadFile(dir_ + "/trajectories.csv"), before);
}

// "out/" names the same folder as "out": the temporary folder must sit beside it, not
// inside it.
TEST_F(DatasetIoTest, TrailingSlashIsTheSameFolder) {
  WriteDataset(SmallDataset(), dir_ + "/");
  ExpectSameDataset(SmallDataset(), ReadDataset(dir_));
  WriteDataset(SmallDataset(), dir_ + "/", /*overwrite=*/true);
  ExpectSameDataset(SmallDataset(), ReadDataset(dir_));
  EXPECT_THAT(Leftovers(), ::testing::IsEmpty());
}

// Each file's size and CRC-32, against the standard's check value: "123456789" has
// CRC-32 cbf43926 (and the empty string 00000000). tracks.csv counts only where it
// exists; a missing file is named.
TEST_F(DatasetIoTest, DescribesEachFileBySizeAndCrc32) {
  fs::create_directories(dir_);
  WriteFile(dir_ + "/meta.json", "123456789");
  WriteFile(dir_ + "/trajectories.csv", "");
  WriteFile(dir_ + "/obstacles.csv", "a");
  EXPECT_EQ(nlohmann::json::parse(DescribeDatasetFiles(dir_)),
            nlohmann::json::parse(R"({"meta.json": {"bytes": 9, "crc32": "cbf43926"},
                                      "trajectories.csv": {"bytes": 0, "crc32": "00000000"},
                                      "obstacles.csv": {"bytes": 1, "crc32": "e8b7be43"}})"));
  WriteFile(dir_ + "/tracks.csv", "123456789");
  EXPECT_EQ(nlohmann::json::parse(DescribeDatasetFiles(dir_))["tracks.csv"]["crc32"], "cbf43926");
  fs::remove(dir_ + "/obstacles.csv");
  try {
    DescribeDatasetFiles(dir_);
    FAIL();
  } catch (const DatasetError& e) {
    EXPECT_THAT(e.what(), HasSubstr(dir_ + "/obstacles.csv: cannot open"));
  }
  EXPECT_THROW(DescribeDatasetFiles(dir_ + "/nowhere"), DatasetError);
}

// A written dataset: one changed byte changes the description, a copy elsewhere does
// not (it describes contents, not a place).
TEST_F(DatasetIoTest, DescriptionFollowsTheContentsNotThePlace) {
  WriteDataset(SmallDataset(), dir_);
  const std::string description = DescribeDatasetFiles(dir_);
  const std::string copy = dir_ + "_copy";
  fs::remove_all(copy);
  fs::copy(dir_, copy, fs::copy_options::recursive);
  EXPECT_EQ(DescribeDatasetFiles(copy), description);
  std::string states = ReadFile(copy + "/trajectories.csv");
  const size_t last_digit = states.find_last_of("0123456789");
  states[last_digit] = states[last_digit] == '1' ? '2' : '1';
  WriteFile(copy + "/trajectories.csv", states);
  EXPECT_NE(DescribeDatasetFiles(copy), description);
  fs::remove_all(copy);
}

TEST_F(DatasetIoTest, EmptyDatasetIsNotWritten) {
  EXPECT_THROW(WriteDataset(Dataset{}, dir_), std::invalid_argument);
  EXPECT_FALSE(fs::exists(dir_));
  EXPECT_THAT(Leftovers(), ::testing::IsEmpty());
}

}  // namespace
}  // namespace glimpse::dataset_test
