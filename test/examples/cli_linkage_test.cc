// What build/glimpse loads. LibTorch's training steps call the BLAS's sgemm_, and the
// first library loaded that defines it serves every call. Debian's Ceres target lists
// ATLAS's libf77blas.so and libatlas.so, which put ATLAS in front of whatever
// libblas.so.3 names (OpenBLAS after scripts/setup.sh, 1.19 times as fast for training
// here); the top-level CMakeLists.txt removes them, and this keeps them out.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cstdio>
#include <string>

namespace glimpse {
namespace {

using ::testing::HasSubstr;
using ::testing::Not;

// ldd's list of the libraries the binary loads and the file each name resolved to.
std::string LoadedLibraries(const std::string& binary) {
  std::string out;
  FILE* pipe = popen(("ldd " + binary + " 2>&1").c_str(), "r");
  if (!pipe) return out;
  char buffer[4096];
  for (size_t n; (n = fread(buffer, 1, sizeof buffer, pipe)) > 0;) out.append(buffer, n);
  pclose(pipe);
  return out;
}

TEST(CliLinkage, TheBlasIsTheOneLibblasSo3NamesNotAtlas) {
  const std::string libraries = LoadedLibraries(GLIMPSE_CLI);
  ASSERT_THAT(libraries, HasSubstr("libtorch_cpu")) << libraries;
  EXPECT_THAT(libraries, HasSubstr("libblas.so.3 =>")) << libraries;
  EXPECT_THAT(libraries, Not(HasSubstr("libf77blas"))) << libraries;
  EXPECT_THAT(libraries, Not(HasSubstr("libatlas"))) << libraries;
}

}  // namespace
}  // namespace glimpse
