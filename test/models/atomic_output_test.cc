// The checks that let a command refuse an output before its work rather than after it:
// each refusal WriteFileAtomically / WriteFolderAtomically would make, made up front.
#include "models/atomic_output.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>

#include "test/scratch_directory.h"

namespace glimpse {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

class AtomicOutputTest : public ::testing::Test {
 protected:

  static std::string Error(const std::function<void()>& f) {
    try {
      f();
    } catch (const std::runtime_error& e) {
      return e.what();
    }
    return "";
  }
  static bool Never(const std::string&) { return false; }
  static bool Always(const std::string&) { return true; }

  testing::ScratchDirectory scratch_{"glimpse_atomic"};
  const std::string dir_ = scratch_.path().string();
};

TEST_F(AtomicOutputTest, AFileInAMissingFolderIsRefusedNamingTheFolder) {
  const std::string path = dir_ + "/missing/fit.json";
  const std::string error = Error([&] { CheckFileOutput(path, true, Always); });
  EXPECT_THAT(error, HasSubstr(path));
  EXPECT_THAT(error, HasSubstr(dir_ + "/missing does not exist"));
  // The write itself refuses the same way, and leaves nothing behind.
  EXPECT_EQ(Error([&] { WriteFileAtomically(path, "{}", true, Always); }), error);
  EXPECT_FALSE(fs::exists(dir_ + "/missing"));
}

TEST_F(AtomicOutputTest, AFileWhoseFolderIsAFileIsRefused) {
  std::ofstream(dir_ + "/plain") << "x";
  EXPECT_THAT(Error([&] { CheckFileOutput(dir_ + "/plain/fit.json", true, Always); }),
              HasSubstr(dir_ + "/plain is not a folder"));
}

TEST_F(AtomicOutputTest, AFileNeverReplacesAFolderEvenWithOverwrite) {
  fs::create_directories(dir_ + "/data");
  std::ofstream(dir_ + "/data/mine.csv") << "kept";
  EXPECT_THAT(Error([&] { CheckFileOutput(dir_ + "/data", true, Always); }),
              HasSubstr("is a folder; refusing to replace it"));
  EXPECT_THAT(Error([&] { WriteFileAtomically(dir_ + "/data", "{}", true, Always); }),
              HasSubstr("is a folder"));
  EXPECT_TRUE(fs::exists(dir_ + "/data/mine.csv"));
}

TEST_F(AtomicOutputTest, AnExistingFileNeedsOverwrite) {
  std::ofstream(dir_ + "/fit.json") << "old";
  EXPECT_THAT(Error([&] { CheckFileOutput(dir_ + "/fit.json", false, Always); }),
              HasSubstr("already exists; pass --force"));
  EXPECT_EQ(Error([&] { CheckFileOutput(dir_ + "/fit.json", true, Always); }), "");
  EXPECT_EQ(Error([&] { CheckFileOutput(dir_ + "/new.json", false, Never); }), "");
  EXPECT_EQ(Error([] { CheckFileOutput("relative_in_the_working_folder.json", false, Never); }), "");
}

// --force replaces only what may_replace recognises: never a user's own file.
TEST_F(AtomicOutputTest, AFileThatIsNotOursIsRefusedEvenWithOverwrite) {
  std::ofstream(dir_ + "/notes.txt") << "precious";
  EXPECT_THAT(Error([&] { CheckFileOutput(dir_ + "/notes.txt", true, Never); }),
              HasSubstr("is not a glimpse output of this kind"));
  EXPECT_THAT(Error([&] { WriteFileAtomically(dir_ + "/notes.txt", "{}", true, Never); }),
              HasSubstr("refusing to replace it, even with --force"));
  std::ifstream in(dir_ + "/notes.txt");
  std::string kept;
  in >> kept;
  EXPECT_EQ(kept, "precious");
}

TEST_F(AtomicOutputTest, FileStartsWithReadsOnlyThePrefix) {
  std::ofstream(dir_ + "/m.bin", std::ios::binary) << "GLMPSDP\nrest";
  EXPECT_TRUE(FileStartsWith(dir_ + "/m.bin", "GLMPSDP\n"));
  EXPECT_FALSE(FileStartsWith(dir_ + "/m.bin", "GLMPSDQ"));
  EXPECT_FALSE(FileStartsWith(dir_ + "/m.bin", "GLMPSDP\nrest and more"));  // too short
  EXPECT_FALSE(FileStartsWith(dir_ + "/missing.bin", "G"));
}

TEST_F(AtomicOutputTest, AFolderThatIsNotOursIsRefusedBeforeAnyWork) {
  fs::create_directories(dir_ + "/user");
  EXPECT_THAT(Error([&] { CheckFolderOutput(dir_ + "/user", true, Never); }),
              HasSubstr("is not a glimpse output"));
  EXPECT_THAT(Error([&] { CheckFolderOutput(dir_ + "/user", false, Always); }),
              HasSubstr("already exists"));
  EXPECT_EQ(Error([&] { CheckFolderOutput(dir_ + "/user", true, Always); }), "");
  EXPECT_THAT(Error([&] { CheckFolderOutput(dir_ + "/no/out", true, Always); }),
              HasSubstr(dir_ + "/no does not exist"));
  bool filled = false;
  EXPECT_THAT(Error([&] {
                WriteFolderAtomically(dir_ + "/user", true, Never,
                                      [&](const std::string&) { filled = true; });
              }),
              HasSubstr("is not a glimpse output"));
  EXPECT_FALSE(filled);
  std::ofstream(dir_ + "/a_file") << "x";
  EXPECT_THAT(Error([&] { CheckFolderOutput(dir_ + "/a_file", true, Always); }),
              HasSubstr("is a file; refusing to replace it with a folder"));
}

}  // namespace
}  // namespace glimpse
