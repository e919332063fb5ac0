// Crash safety: stage-1 training killed with SIGKILL at random moments, again and again, always
// leaves its last complete checkpoint loadable, and resuming from it ends with the checkpoint an
// uninterrupted run writes, bit for bit.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <iostream>
#include <random>
#include <thread>

#include "core/io/checkpoint.h"
#include "experiments/pipeline/stage1.h"
#include "tests/checkpoint_files.h"
#include "tests/cli_runner.h"
#include "tests/test_paths.h"

namespace fs = std::filesystem;

namespace sg {
namespace {

using testing::Q;

// Starts `supergseg <args>` (output discarded), kills it with SIGKILL after `delay`; returns
// whether it was still running then.
bool RunAndKill(const std::string& args, std::chrono::milliseconds delay) {
  const std::string command =
      "exec '" + testing::CliPath().string() + "' " + args + " >/dev/null 2>&1";
  const pid_t pid = fork();
  if (pid == 0) {
    execl("/bin/sh", "sh", "-c", command.c_str(), static_cast<char*>(nullptr));
    _exit(127);
  }
  std::this_thread::sleep_for(delay);
  const bool running = waitpid(pid, nullptr, WNOHANG) == 0;
  kill(pid, SIGKILL);
  waitpid(pid, nullptr, 0);
  return running;
}

TEST(KillDuringTraining, LeavesALoadableCheckpointAndResumesToTheSameResult) {
  const fs::path root = testing::MakeTempDir("kill");
  ASSERT_EQ(
      testing::RunCli("synth --preset tiny --seed 4 --out " + Q(root / "scene"), root).exit_code,
      0);
  const std::string settings = " --set stage1.iterations=150 --set stage1.checkpoint_every=10";
  const std::string fresh =
      "train --stage 1 --data " + Q(root / "scene") + settings + " --overwrite --out ";
  const auto started = std::chrono::steady_clock::now();
  const testing::CliResult reference = testing::RunCli(fresh + Q(root / "reference"), root);
  ASSERT_EQ(reference.exit_code, 0) << reference.err;
  // The kill delays are set for an uninterrupted run of about 2 s; a slower machine or build
  // (sanitizers, shared cores) stretches them in proportion, so the kills still land mid-run.
  const double reference_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - started).count();
  const double stretch = std::max(1.0, reference_ms / 2000.0);

  const fs::path run = root / "killed";
  std::mt19937 rng(11);
  std::uniform_int_distribution<int> delay_ms(static_cast<int>(400 * stretch),
                                              static_cast<int>(2500 * stretch));
  int kills = 0, checkpoints_seen = 0, temporaries_seen = 0;
  for (int attempt = 0; attempt < 6; ++attempt) {
    const bool resume = !LatestStage1Checkpoint(run).empty();
    const std::string args =
        resume ? "train --stage 1 --out " + Q(run) + " --resume" : fresh + Q(run);
    kills += RunAndKill(args, std::chrono::milliseconds(delay_ms(rng)));
    const fs::path latest = LatestStage1Checkpoint(run);
    if (latest.empty()) continue;
    ++checkpoints_seen;
    // A write the kill interrupted leaves only a hidden temporary file: every checkpoint under
    // its final name is complete, and the latest of them (the final one, else the highest
    // iteration) is what resuming takes.
    fs::path newest;
    for (const auto& e : fs::directory_iterator(run / "checkpoints")) {
      const std::string name = e.path().filename().string();
      if (name.front() == '.') {
        ++temporaries_seen;
        continue;
      }
      ParameterStore store;
      EXPECT_NO_THROW(ReadCheckpoint(e.path(), &store)) << e.path() << " is torn";
      if (name == "stage1.ckpt" ||
          (newest.filename() != "stage1.ckpt" && name > newest.filename().string()))
        newest = e.path();
    }
    EXPECT_EQ(latest, newest);
  }
  EXPECT_GE(kills, 3) << "training finished before most kills; the test needs longer runs";
  ASSERT_GE(checkpoints_seen, 1);

  const testing::CliResult finished =
      testing::RunCli("train --stage 1 --out " + Q(run) + " --resume", root);
  ASSERT_EQ(finished.exit_code, 0) << finished.err;
  // The whole file, not only the tensors: Adam's moments and counters, the growing statistics and
  // the RNG states must have been restored too.
  testing::ExpectIdenticalCheckpointFiles(Stage1CheckpointPath(root / "reference"),
                                          Stage1CheckpointPath(run));
  // So must every intermediate checkpoint the resumed runs wrote.
  for (const auto& e : fs::directory_iterator(run / "checkpoints")) {
    const fs::path same = root / "reference" / "checkpoints" / e.path().filename();
    if (e.path().filename().string().front() != '.' && fs::exists(same))
      testing::ExpectIdenticalCheckpointFiles(same, e.path());
  }
  std::cout << "kills " << kills << ", interrupted writes left " << temporaries_seen
            << " temporary files\n";
  fs::remove_all(root);
}

}  // namespace
}  // namespace sg
