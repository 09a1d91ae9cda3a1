// Tests for models/strict_json.h: what nlohmann::json alone would accept and glimpse
// must not.
#include "models/strict_json.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <stdexcept>
#include <string>

namespace glimpse {
namespace {

using ::testing::HasSubstr;

std::string Why(const std::string& text) {
  try {
    ParseStrictJson(text);
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(ParseStrictJsonTest, ReadsWhatTheParserReads) {
  const auto j = ParseStrictJson(R"({"a": {"b": [1, {"c": 2}]}, "d": "x"})");
  EXPECT_EQ(j["a"]["b"][1]["c"], 2);
  EXPECT_EQ(j["d"], "x");
  // One key in two different objects is no repeat.
  EXPECT_EQ(Why(R"({"a": {"k": 1}, "b": {"k": 2}, "k": 3})"), "(no error)");
  EXPECT_EQ(Why(R"([{"k": 1}, {"k": 2}])"), "(no error)");
}

TEST(ParseStrictJsonTest, RefusesARepeatedKeyAtAnyDepth) {
  EXPECT_EQ(Why(R"({"r_obs": 50, "r_obs": 60})"), "key 'r_obs' appears twice in one object");
  EXPECT_EQ(Why(R"({"truth": {"p": 1, "q": 2, "p": 3}})"), "key 'p' appears twice in one object");
  // The inner object closed: its keys do not count against the outer one's.
  EXPECT_EQ(Why(R"({"a": {"x": 1}, "x": 2, "a": 3})"), "key 'a' appears twice in one object");
}

TEST(ParseStrictJsonTest, RefusesANulByteAndWhatThePlainParserRefuses) {
  // The plain parser stops at the NUL and returns the object before it.
  EXPECT_EQ(nlohmann::json::parse(std::string("{\"a\": 1}\0{{", 10))["a"], 1);
  EXPECT_EQ(Why(std::string("{\"a\": 1}\0{{", 10)), "a NUL byte in the text");
  EXPECT_THAT(Why(R"({"a": )"), HasSubstr("parse error"));
  EXPECT_THAT(Why(R"({"a": 1} x)"), HasSubstr("parse error"));
}

}  // namespace
}  // namespace glimpse
