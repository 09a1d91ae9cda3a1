// A fresh, empty folder for one test, removed when the test ends: named by `prefix`,
// the process and the running test, so tests in parallel processes never share one.
//
//   class MyTest : public ::testing::Test {
//    protected:
//     testing::ScratchDirectory scratch_{"glimpse_my"};  // scratch_.path()
//   };
#pragma once

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <string>

namespace glimpse::testing {

class ScratchDirectory {
 public:
  explicit ScratchDirectory(const std::string& prefix) {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    // Appended: "_" + std::string(...) draws GCC 12's -Wrestrict false positive.
    std::string name = prefix;
    name.append("_").append(std::to_string(::getpid()));
    if (info) name.append("_").append(info->name());
    path_ = std::filesystem::temp_directory_path() / name;
    std::filesystem::remove_all(path_);
    std::filesystem::create_directories(path_);
  }
  ~ScratchDirectory() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  ScratchDirectory(const ScratchDirectory&) = delete;
  ScratchDirectory& operator=(const ScratchDirectory&) = delete;

  const std::filesystem::path& path() const { return path_; }

 private:
  std::filesystem::path path_;
};

}  // namespace glimpse::testing
