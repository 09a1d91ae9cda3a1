// Flag values a fuzzer found that crashed glimpse, hung it, took memory without bound
// or ran as if something else had been asked: each is now a one-line error before the
// work.
#include <sys/stat.h>

#include "test/examples/cli_test_fixture.h"

namespace glimpse::cli_test {
namespace {

TEST_F(CliTest, FlagValuesThatCrashedOrRanAwayAreRefused) {
  const std::string data = " --data " + Data().string();
  const auto train = [&](const std::string& flags) {
    return Glimpse("train-policy" + data + " --out " + (dir_ / "t.gdp").string() + " " + flags);
  };
  // A million threads crashed OpenMP's pool (SIGSEGV).
  ExpectOneLineError(Glimpse("estimate" + data + " --threads 1000000"),
                     "--threads = 1000000; must be in [0, 1024]");
  ExpectOneLineError(Glimpse("simulate --scenario paper-obs-1 --trajectories 2 --threads 5000 "
                             "--out " + (dir_ / "threads").string()),
                     "--threads = 5000");
  ExpectOneLineError(train("--threads 5000"), "--threads = 5000");
  // 2^31 - 1 trajectories ended in std::bad_alloc, naming nothing.
  ExpectOneLineError(Glimpse("simulate --scenario paper-obs-1 --trajectories 2147483647 --out " +
                             (dir_ / "many").string()),
                     "--trajectories = 2147483647; must be in [1, 100000]");
  ExpectOneLineError(Glimpse("demo --trajectories 100001"), "--trajectories = 100001");
  ExpectOneLineError(Glimpse("estimate" + data + " --bootstrap 2147483647"),
                     "--bootstrap = 2147483647; must be in [0, 10000]");
  // A plan spans stride x horizon steps in int: 2^29 overflowed (SIGSEGV).
  ExpectOneLineError(train("--action-stride 536870911"),
                     "--action-stride = 536870911; must be in [1, 65536]");
  ExpectOneLineError(train("--batch-size 2147483647"),
                     "batch_size = 2147483647; must be in [1, 65536]");
  // LibTorch's allocation failure was a 4 KB stack trace naming no option.
  ExpectOneLineError(train("--down-dims 100000"), "down_dims entry 100000; at most 8192");
  ExpectOneLineError(train("--kernel-size 2147483647"),
                     "kernel_size = 2147483647; at most 63");
  // Trained to NaN weights with exit 0.
  ExpectOneLineError(train("--learning-rate 99999999999999999999"),
                     "learning_rate = 1e+20; must be in (0, 1]");
  EXPECT_FALSE(fs::exists(dir_ / "t.gdp"));
}

TEST_F(CliTest, ValuesThatRanAsSomethingElseAreRefused) {
  const std::string data = " --data " + Data().string();
  // An empty value was read as 0 (temperature 0, seed 0) or as no --out at all.
  for (const std::string flags : {"--seed ''", "--out ''", "--threads=", "--params ''"}) {
    const CommandResult r = Glimpse("estimate" + data + " " + flags);
    ExpectOneLineError(r, "is given an empty value");
    EXPECT_EQ(r.status, 2) << flags;
  }
  // Seeds past 2^64 - 1 saturated to it: two seeds, one dataset.
  ExpectOneLineError(Glimpse("simulate --scenario paper-obs-1 --seed 99999999999999999999 --out " +
                             (dir_ / "seed").string()),
                     "is not a decimal integer below 2^64");
  EXPECT_FALSE(fs::exists(dir_ / "seed"));
  ExpectOneLineError(Glimpse("estimate" + data + " --seed 0x10"), "not a decimal integer");
  // A parameter given twice: the second silently won.
  ExpectOneLineError(Glimpse("estimate" + data + " --bounds r_obs=20:90,r_obs=30:80"),
                     "--bounds gives r_obs twice");
  ExpectOneLineError(Glimpse("estimate" + data + " --start r_obs=50,r_obs=60"),
                     "--start gives r_obs twice");
  // An infinite agent radius collided everywhere, with exit 0.
  ExpectOneLineError(Glimpse("rollout --model " + (dir_ / "none.gdp").string() +
                             " --agent-radius inf"),
                     "--agent-radius = inf; must be in [0, the world's diagonal 800]");
}

TEST_F(CliTest, OutputPathsThatAreNotPlainFilesAreRefusedBeforeTheWork) {
  const std::string data = " --data " + Data().string();
  // Recognising an existing output reads it: on a FIFO that blocked forever.
  const fs::path fifo = dir_ / "fifo";
  fs::remove(fifo);
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  ExpectOneLineError(Glimpse("estimate" + data + " --out " + fifo.string() + " --force"),
                     "exists and is not a regular file");
  // "newdir/" wrote a file called newdir.
  ExpectOneLineError(Glimpse("estimate" + data + " --out " + (dir_ / "newdir/").string()),
                     "names a folder, not a file");
  EXPECT_FALSE(fs::exists(dir_ / "newdir"));
  // The checkpoint in the model's place trained, then failed, and left it there.
  const fs::path model = dir_ / "same.gdp";
  ExpectOneLineError(Glimpse("train-policy" + data + " --out " + model.string() +
                             " --checkpoint " + model.string()),
                     "--checkpoint is --out");
  // The same file by another path.
  ExpectOneLineError(Glimpse("train-policy" + data + " --out " + model.string() +
                             " --checkpoint " + (dir_ / "." / "same.gdp").string()),
                     "--checkpoint is --out");
  EXPECT_FALSE(fs::exists(model));
}

}  // namespace
}  // namespace glimpse::cli_test
