// Tests for models/dataset_io.h's reader on values that parse but cannot be meant (a
// corrupt or mistyped file): each is refused naming the file and field, where estimate
// and evaluate used to give null results with exit 0.
#include <string>
#include <vector>

#include "test/models/dataset_test_fixture.h"

namespace glimpse::dataset_test {
namespace {

TEST_F(DatasetIoTest, RecordedNoiseOutsideWhatSimulateAllowsIsRejected) {
  WriteDataset(SmallDataset(), dir_);
  // v: at most one world diagonal (800) a step; omega: pi / 4; or 0, or >= 1e-9.
  for (const std::vector<double>& sigma :
       {std::vector<double>{1e308, 0.0, 0.0}, {0.0, 0.8, 0.0}, {1e-300, 0.0, 0.0}}) {
    EditMeta(dir_, [&](nlohmann::json& m) { m["noise"]["sigma"] = sigma; });
    const std::string error = ReadError(dir_);
    EXPECT_THAT(error, HasSubstr("meta.json: field 'noise.sigma'")) << sigma[0];
    EXPECT_THAT(error, HasSubstr("must be 0 or in [1e-09, ")) << sigma[0];
  }
  EditMeta(dir_, [](nlohmann::json& m) { m["noise"]["sigma"] = {800.0, 0.785, 1e-9}; });
  EXPECT_EQ(ReadError(dir_), "(no error)");
}

TEST_F(DatasetIoTest, AnEmptyLapseBoxIsRejectedWhenTheLapseIsUsed) {
  WriteDataset(SmallDataset(), dir_);
  EditMeta(dir_, [](nlohmann::json& m) {
    m["noise"]["lapse_lower"] = {0.0, 0.0, 0.0};
    m["noise"]["lapse_upper"] = {0.0, 0.0, 0.0};
  });
  EXPECT_EQ(ReadError(dir_), "(no error)");  // lapse 0: the box is never used
  EditMeta(dir_, [](nlohmann::json& m) { m["noise"]["lapse"] = 0.1; });
  EXPECT_THAT(ReadError(dir_), HasSubstr("field 'noise.lapse_upper' entry 0 must exceed"));
}

TEST_F(DatasetIoTest, ATrajectoryLongerThanMaxStepsIsRejected) {
  WriteDataset(SmallDataset(), dir_);
  size_t longest = 0;
  for (const Trajectory& t : SmallDataset().trajectories)
    longest = std::max(longest, t.states.size());
  // max_steps steps after the start: max_steps + 1 states at most.
  EditMeta(dir_, [&](nlohmann::json& m) { m["max_steps"] = longest - 1; });
  EXPECT_EQ(ReadError(dir_), "(no error)");
  EditMeta(dir_, [&](nlohmann::json& m) { m["max_steps"] = longest - 2; });
  EXPECT_THAT(ReadError(dir_), HasSubstr("longer than meta.json's max_steps"));
}

TEST_F(DatasetIoTest, ATrajectoryThatStartsElsewhereIsRejected) {
  WriteDataset(SmallDataset(), dir_);
  EditMeta(dir_, [](nlohmann::json& m) { m["world"]["start"][0] = 101.0; });
  const std::string error = ReadError(dir_);
  EXPECT_THAT(error, HasSubstr("trajectories.csv:2: trajectory 0 does not start at"));
  EXPECT_THAT(error, HasSubstr("world.start"));
  WriteDataset(SmallDataset(), dir_, /*overwrite=*/true);
  EditMeta(dir_, [](nlohmann::json& m) { m["world"]["start"][3] = 0.5; });  // psi
  EXPECT_THAT(ReadError(dir_), HasSubstr("does not start at"));
}

TEST_F(DatasetIoTest, PositionsAMillionDiagonalsOutAreRejected) {
  EXPECT_THAT(ErrorWithField("trajectories.csv", 5, 2, "1e308"),
              HasSubstr("trajectories.csv:5: field 'x': the position lies more than a million"));
  EXPECT_THAT(ErrorWithField("obstacles.csv", 2, 4, "-1e300"),
              HasSubstr("obstacles.csv:2: field 'x': the centre lies more than a million"));
  // Far outside the world but not absurd: an agent may leave it.
  EXPECT_EQ(ErrorWithField("trajectories.csv", 5, 2, "-5000"), "(no error)");
}

TEST_F(DatasetIoTest, AnObstacleWiderThanTheWorldIsRejected) {
  EXPECT_THAT(ErrorWithField("obstacles.csv", 2, 5, "1e308"),
              HasSubstr("field 'radius': must be in [0, the world's diagonal]"));
}

TEST_F(DatasetIoTest, EveryObstacleColumnMustBeANumberEvenWhereUnused) {
  // Line 2 is a static obstacle: its velocity and frame_dt are not used.
  EXPECT_THAT(ErrorWithField("obstacles.csv", 2, 6, "abc"),
              HasSubstr("field 'vx': 'abc' is not a number"));
  EXPECT_THAT(ErrorWithField("obstacles.csv", 2, 8, "NaN"),
              HasSubstr("field 'frame_dt': 'NaN' is not finite"));
}

TEST_F(DatasetIoTest, ANulByteInMetaJsonIsRejected) {
  WriteDataset(SmallDataset(), dir_);
  const std::string meta = ReadFile(dir_ + "/meta.json");
  // The parser would stop at the NUL and accept the valid JSON before it.
  WriteFile(dir_ + "/meta.json", meta + std::string(1, '\0') + "garbage {{");
  EXPECT_THAT(ReadError(dir_), HasSubstr("meta.json: malformed JSON: a NUL byte"));
  // A key given twice: the parser alone keeps the last.
  WriteFile(dir_ + "/meta.json", "{\"seed\": 7, " + meta.substr(meta.find('{') + 1));
  EXPECT_THAT(ReadError(dir_), HasSubstr("meta.json: malformed JSON: key 'seed' appears twice"));
}

TEST_F(DatasetIoTest, QuotedCellsAreEscapedAndShortened) {
  // A NUL in a cell used to end the message there.
  const std::string nul = ErrorWithField("trajectories.csv", 3, 2, std::string("101\0.5", 6));
  EXPECT_THAT(nul, HasSubstr("field 'x': '101\\0.5' is not a number"));
  const std::string huge = ErrorWithField("trajectories.csv", 3, 2, std::string(100000, '7') + "x");
  EXPECT_THAT(huge, HasSubstr("... (100001 bytes)' is not a number"));
  EXPECT_LT(huge.size(), 400u);
}

TEST_F(DatasetIoTest, ACsvByteOrderMarkIsSkippedAndAFolderIsNamed) {
  WriteDataset(SmallDataset(), dir_);
  const fs::path csv = dir_ + "/trajectories.csv";
  WriteFile(csv, "\xEF\xBB\xBF" + ReadFile(csv));
  ExpectSameDataset(ReadDataset(dir_), SmallDataset());
  fs::remove(dir_ + "/obstacles.csv");
  fs::create_directory(dir_ + "/obstacles.csv");
  EXPECT_THAT(ReadError(dir_), HasSubstr("obstacles.csv: is a folder, not a file"));
}

}  // namespace
}  // namespace glimpse::dataset_test
