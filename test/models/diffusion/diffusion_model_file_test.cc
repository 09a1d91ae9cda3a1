#include "models/diffusion/diffusion_model_file.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "test/models/diffusion/small_diffusion_model.h"
#include "test/scratch_directory.h"

namespace glimpse {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

class DiffusionModelFileTest : public ::testing::Test {
 protected:
  std::string Path(const std::string& name) const { return (dir_ / name).string(); }
  std::string Bytes(const std::string& path) const {
    std::ifstream in(path, std::ios::binary);
    std::stringstream s;
    s << in.rdbuf();
    return s.str();
  }
  void Put(const std::string& path, const std::string& bytes) const {
    std::ofstream(path, std::ios::binary) << bytes;
  }
  // The error ReadDiffusionModel gives for `path`, or "(no error)".
  static std::string ReadError(const std::string& path) {
    try {
      ReadDiffusionModel(path);
    } catch (const std::runtime_error& e) {
      return e.what();
    }
    return "(no error)";
  }
  testing::ScratchDirectory scratch_{"glimpse_model_file"};
  const fs::path dir_ = scratch_.path();
};

TEST_F(DiffusionModelFileTest, RoundTripIsExact) {
  const DiffusionModel m = SmallDiffusionModel();
  WriteDiffusionModel(Path("m.gdp"), m, false);
  const DiffusionModel r = ReadDiffusionModel(Path("m.gdp"));
  EXPECT_EQ(r.unet, m.unet);
  EXPECT_EQ(r.observation, m.observation);
  EXPECT_EQ(r.policy, m.policy);
  EXPECT_EQ(r.normalizer.min(), m.normalizer.min());
  EXPECT_EQ(r.normalizer.max(), m.normalizer.max());
  EXPECT_THAT(r.training_json, HasSubstr("test"));
  ASSERT_EQ(r.weights.size(), m.weights.size());
  for (const auto& [name, t] : m.weights) {
    EXPECT_EQ(r.weights.at(name).shape, t.shape) << name;
    EXPECT_EQ(r.weights.at(name).values, t.values) << name;
  }
}

TEST_F(DiffusionModelFileTest, CrossAttentionRoundTripIsExact) {
  DiffusionModel m = SmallDiffusionModel();
  m.unet.conditioning = UnetConditioning::kCrossAttention;
  m.unet.attention_heads = 2;
  m.unet.cond_tokens = m.observation.observation_steps;
  m.unet.token_dim = 6;
  m.weights = RandomUnetWeights(m.unet, 8, 0.3f);
  WriteDiffusionModel(Path("x.gdp"), m, false);
  const DiffusionModel r = ReadDiffusionModel(Path("x.gdp"));
  EXPECT_EQ(r.unet, m.unet);
  EXPECT_EQ(r.unet.conditioning, UnetConditioning::kCrossAttention);
  ASSERT_EQ(r.weights.size(), m.weights.size());
  for (const auto& [name, t] : m.weights) EXPECT_EQ(r.weights.at(name).values, t.values) << name;
}

// `bytes` (a model file) with `from` in its JSON header replaced by `to`, and the
// header's length field to match.
std::string ReplaceInHeader(const std::string& bytes, const std::string& from,
                            const std::string& to) {
  uint64_t size = 0;
  std::memcpy(&size, bytes.data() + 12, sizeof(size));
  std::string header = bytes.substr(20, size);
  const size_t at = header.find(from);
  if (at == std::string::npos) return "(" + from + " is not in the header)";
  header.replace(at, from.size(), to);
  const uint64_t new_size = header.size();
  std::string out = bytes.substr(0, 12);
  out.append(reinterpret_cast<const char*>(&new_size), sizeof(new_size));
  return out + header + bytes.substr(20 + size);
}

TEST_F(DiffusionModelFileTest, FileWithoutConditioningIsFilmAndUnknownIsRefused) {
  WriteDiffusionModel(Path("m.gdp"), SmallDiffusionModel(), false);
  const std::string good = Bytes(Path("m.gdp"));
  const std::string field = R"("conditioning":"film",)";
  // As written before the field existed.
  Put(Path("old.gdp"), ReplaceInHeader(good, field, ""));
  ASSERT_EQ(Bytes(Path("old.gdp")).find("conditioning"), std::string::npos);
  const DiffusionModel r = ReadDiffusionModel(Path("old.gdp"));
  EXPECT_EQ(r.unet.conditioning, UnetConditioning::kFilm);
  EXPECT_EQ(r.unet, SmallDiffusionModel().unet);

  Put(Path("other.gdp"), ReplaceInHeader(good, field, R"("conditioning":"attn!",)"));
  EXPECT_THAT(ReadError(Path("other.gdp")), HasSubstr("other.gdp"));
  EXPECT_THAT(ReadError(Path("other.gdp")), HasSubstr("unet.conditioning = 'attn!'"));
}

TEST_F(DiffusionModelFileTest, FrameRoundTripsOldFilesAreWorldAndUnknownIsRefused) {
  DiffusionModel m = SmallDiffusionModel();
  m.observation.frame = PolicyFrame::kAgent;
  WriteDiffusionModel(Path("agent.gdp"), m, false);
  EXPECT_EQ(ReadDiffusionModel(Path("agent.gdp")).observation.frame, PolicyFrame::kAgent);
  m.observation.frame = PolicyFrame::kGoal;
  WriteDiffusionModel(Path("goal.gdp"), m, false);
  EXPECT_EQ(ReadDiffusionModel(Path("goal.gdp")).observation.frame, PolicyFrame::kGoal);

  WriteDiffusionModel(Path("m.gdp"), SmallDiffusionModel(), false);
  const std::string good = Bytes(Path("m.gdp"));
  const std::string field = R"("frame":"world",)";
  Put(Path("old.gdp"), ReplaceInHeader(good, field, ""));
  ASSERT_EQ(Bytes(Path("old.gdp")).find("frame"), std::string::npos);
  EXPECT_EQ(ReadDiffusionModel(Path("old.gdp")).observation, SmallDiffusionModel().observation);

  Put(Path("other.gdp"), ReplaceInHeader(good, field, R"("frame":"body",)"));
  EXPECT_THAT(ReadError(Path("other.gdp")), HasSubstr("other.gdp"));
  EXPECT_THAT(ReadError(Path("other.gdp")), HasSubstr("observation.frame = 'body'"));
}

TEST_F(DiffusionModelFileTest, NeverOverwritesUnlessAsked) {
  Put(Path("m.gdp"), "mine");
  EXPECT_THROW(WriteDiffusionModel(Path("m.gdp"), SmallDiffusionModel(), false), std::runtime_error);
  // Not even when asked: the file is not a model file, so it is the user's.
  EXPECT_THROW(WriteDiffusionModel(Path("m.gdp"), SmallDiffusionModel(), true), std::runtime_error);
  EXPECT_EQ(Bytes(Path("m.gdp")), "mine");
  EXPECT_FALSE(IsDiffusionModelFile(Path("m.gdp")));
  std::filesystem::remove(Path("m.gdp"));
  WriteDiffusionModel(Path("m.gdp"), SmallDiffusionModel(), false);
  EXPECT_TRUE(IsDiffusionModelFile(Path("m.gdp")));
  EXPECT_THROW(WriteDiffusionModel(Path("m.gdp"), SmallDiffusionModel(), false), std::runtime_error);
  WriteDiffusionModel(Path("m.gdp"), SmallDiffusionModel(), true);  // a model: replaced
  EXPECT_NO_THROW(ReadDiffusionModel(Path("m.gdp")));
}

TEST_F(DiffusionModelFileTest, RefusesMissingCorruptCutAndOtherVersions) {
  EXPECT_THAT(ReadError(Path("none.gdp")), HasSubstr("none.gdp: cannot open"));
  Put(Path("text.gdp"), "this is not a model at all, just text");
  EXPECT_THAT(ReadError(Path("text.gdp")), HasSubstr("magic"));

  WriteDiffusionModel(Path("m.gdp"), SmallDiffusionModel(), false);
  const std::string good = Bytes(Path("m.gdp"));
  Put(Path("cut.gdp"), good.substr(0, good.size() - 100));
  EXPECT_THAT(ReadError(Path("cut.gdp")), HasSubstr("cut short"));

  std::string v2 = good;
  const uint32_t version = 2;
  std::memcpy(v2.data() + 8, &version, sizeof(version));
  Put(Path("v2.gdp"), v2);
  EXPECT_THAT(ReadError(Path("v2.gdp")), HasSubstr("format version 2"));

  std::string bad_header = good;
  bad_header[25] = '#';  // inside the JSON header
  Put(Path("header.gdp"), bad_header);
  EXPECT_THAT(ReadError(Path("header.gdp")), HasSubstr("header.gdp"));
}

// The file's header edited by `change`, its length field rewritten to match.
std::string WithHeader(const std::string& file, const std::function<void(nlohmann::json&)>& change) {
  uint64_t size = 0;
  std::memcpy(&size, file.data() + 12, sizeof(size));
  nlohmann::json header = nlohmann::json::parse(file.substr(20, size));
  change(header);
  const std::string text = header.dump();
  std::string out = file.substr(0, 20) + text + file.substr(20 + size);
  const uint64_t new_size = text.size();
  std::memcpy(out.data() + 12, &new_size, sizeof(new_size));
  return out;
}

// Headers whose sizes add up but whose tensors alias, repeat or wrap: the check that
// the header describes every byte once passed them.
TEST_F(DiffusionModelFileTest, RefusesTensorsThatOverlapRepeatOrHaveNegativeDimensions) {
  WriteDiffusionModel(Path("m.gdp"), SmallDiffusionModel(), false);
  const std::string good = Bytes(Path("m.gdp"));
  ASSERT_NO_THROW(ReadDiffusionModel(Path("m.gdp")));
  Put(Path("same.gdp"), WithHeader(good, [](nlohmann::json&) {}));
  EXPECT_NO_THROW(ReadDiffusionModel(Path("same.gdp")));  // the helper changes nothing itself

  Put(Path("swapped.gdp"), WithHeader(good, [](nlohmann::json& h) {
        std::swap(h["tensors"][0]["offset"], h["tensors"][1]["offset"]);
      }));
  EXPECT_THAT(ReadError(Path("swapped.gdp")), HasSubstr("not where the one before it ends"));
  Put(Path("twice.gdp"), WithHeader(good, [](nlohmann::json& h) {
        h["tensors"][1]["name"] = h["tensors"][0]["name"];
      }));
  EXPECT_THAT(ReadError(Path("twice.gdp")), HasSubstr("appears twice"));
  Put(Path("negative.gdp"), WithHeader(good, [](nlohmann::json& h) {
        auto& shape = h["tensors"][0]["shape"];
        shape = nlohmann::json::array({-1, -1});  // a positive product of two negatives
      }));
  EXPECT_THAT(ReadError(Path("negative.gdp")), HasSubstr("negative dimension"));
  Put(Path("huge.gdp"), WithHeader(good, [](nlohmann::json& h) {
        h["tensors"][0]["shape"] = nlohmann::json::array({int64_t{1} << 40, int64_t{1} << 40});
      }));
  EXPECT_THAT(ReadError(Path("huge.gdp")), HasSubstr("runs past the end of the file"));
}

// Header fields: a missing key or a wrong type names its field, a number that is not
// an integer is not cut to one, bytes after a NUL are not ignored, and sizes that would
// take gigabytes or overflow a plan are refused.
TEST_F(DiffusionModelFileTest, HeaderFieldErrorsNameTheField) {
  WriteDiffusionModel(Path("m.gdp"), SmallDiffusionModel(), false);
  const std::string good = Bytes(Path("m.gdp"));
  const std::vector<std::pair<std::function<void(nlohmann::json&)>, std::string>> cases = {
      {[](nlohmann::json& h) { h["policy"]["executed_actions"] = 3.9; },
       "header field 'policy.executed_actions' is not an integer"},
      {[](nlohmann::json& h) { h["observation"]["observation_steps"] = 1e308; },
       "header field 'observation.observation_steps' is not an integer"},
      {[](nlohmann::json& h) { h["unet"]["down_dims"][0] = "wide"; },
       "header field 'unet.down_dims' is not an integer"},
      {[](nlohmann::json& h) { h["policy"].erase("sampler"); },
       "header field 'policy.sampler' is missing"},
      {[](nlohmann::json& h) { h["observation"]["position_scale"] = "one"; },
       "header field 'observation.position_scale' is not a number"},
      {[](nlohmann::json& h) { h["policy"]["body_fixed_sensor"] = 1; },
       "header field 'policy.body_fixed_sensor' is not true or false"},
      {[](nlohmann::json& h) { h["unet"]["horizon"] = 1 << 20; },
       "horizon = 1048576; at most 1024"},
      {[](nlohmann::json& h) { h["normalizer"]["max"] = {1e308, 1e308, 1e308};
                               h["normalizer"]["min"] = {-1e308, -1e308, -1e308}; },
       "normalizer entry 0 has a range wider than a double"},
  };
  for (size_t k = 0; k < cases.size(); ++k) {
    const std::string path = Path("case" + std::to_string(k) + ".gdp");
    Put(path, WithHeader(good, cases[k].first));
    const std::string error = ReadError(path);
    EXPECT_THAT(error, HasSubstr(cases[k].second)) << k;
    EXPECT_THAT(error, HasSubstr(path)) << k;
  }
  // A NUL inside the header's length, after valid JSON: the parser would stop there.
  uint64_t size = 0;
  std::memcpy(&size, good.data() + 12, sizeof(size));
  const std::string text = good.substr(20, size) + std::string(1, '\0') + "garbage{{";
  std::string nul = good.substr(0, 20) + text + good.substr(20 + size);
  const uint64_t new_size = text.size();
  std::memcpy(nul.data() + 12, &new_size, sizeof(new_size));
  Put(Path("nul.gdp"), nul);
  EXPECT_THAT(ReadError(Path("nul.gdp")), HasSubstr("header: a NUL byte in the text"));
}

TEST_F(DiffusionModelFileTest, RefusesInconsistentModels) {
  DiffusionModel m = SmallDiffusionModel();
  m.unet.cond_dim += 1;
  std::string why;
  EXPECT_FALSE(m.IsValid(&why));
  EXPECT_THAT(why, HasSubstr("cond_dim"));
  EXPECT_THROW(WriteDiffusionModel(Path("bad.gdp"), m, false), std::runtime_error);
  EXPECT_FALSE(fs::exists(Path("bad.gdp")));
}

}  // namespace
}  // namespace glimpse
