// The one argument of the example programs: an optional number of trajectories.
//
// Examples are read as recipes, so they keep their argument handling to this one call;
// it holds them to the command line's rules all the same: --help prints the usage and
// exits 0, anything but a positive integer is a one-line error and exit 2.
#pragma once

#include <charconv>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <system_error>

namespace glimpse::examples {

inline int TrajectoriesArgument(int argc, char** argv, int fallback) {
  const char* usage = "usage: %s [trajectories]   (a positive integer; default %d)\n";
  if (argc > 2) {
    std::fprintf(stderr, "%s: error: one argument at most; ", argv[0]);
    std::fprintf(stderr, usage, argv[0], fallback);
    std::exit(2);
  }
  if (argc < 2) return fallback;
  const char* arg = argv[1];
  if (std::strcmp(arg, "--help") == 0 || std::strcmp(arg, "-h") == 0) {
    std::printf(usage, argv[0], fallback);
    std::exit(0);
  }
  int n = 0;
  const char* end = arg + std::strlen(arg);
  const auto [ptr, ec] = std::from_chars(arg, end, n);
  if (ec != std::errc() || ptr != end || n < 1) {
    std::fprintf(stderr, "%s: error: trajectories '%s' is not a positive integer\n", argv[0],
                 arg);
    std::exit(2);
  }
  return n;
}

}  // namespace glimpse::examples
