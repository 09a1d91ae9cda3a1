// Tests for models/error_text.h: numbers and quoted input text in one-line errors.
#include "models/error_text.h"

#include <gtest/gtest.h>

#include <string>

namespace glimpse {
namespace {

TEST(ShownNumberTest, PrintsWhatAPersonWouldWrite) {
  EXPECT_EQ(ShownNumber(1.7), "1.7");
  EXPECT_EQ(ShownNumber(-1e308), "-1e+308");  // std::to_string: 309 digits
  EXPECT_EQ(ShownNumber(1e-9), "1e-09");      // std::to_string: "0.000000"
  EXPECT_EQ(ShownNumber(0.5236), "0.5236");
}

TEST(PrintableTest, EscapesControlBytesAndKeepsTheRest) {
  EXPECT_EQ(Printable("a\nb\rc\td"), "a\\nb\\rc\\td");
  EXPECT_EQ(Printable(std::string("x\0y", 3)), "x\\0y");
  EXPECT_EQ(Printable("\x01\x7f"), "\\x01\\x7f");
  EXPECT_EQ(Printable("caf\xC3\xA9 ok"), "caf\xC3\xA9 ok");  // UTF-8 as it is
}

TEST(PrintableTest, CutsLongTextAndSaysHowLongItWas) {
  EXPECT_EQ(Printable(std::string(80, 'a')), std::string(80, 'a'));
  EXPECT_EQ(Printable(std::string(81, 'a')), std::string(80, 'a') + "... (81 bytes)");
  EXPECT_EQ(Printable("abcdef", 3), "abc... (6 bytes)");
  EXPECT_EQ(Printable(std::string(1000, 'a'), std::string::npos), std::string(1000, 'a'));
}

}  // namespace
}  // namespace glimpse
