// The run folder's promises at the command line: bad inputs leave nothing in RUN, a run being
// written is held (a second writer stops at once naming the holder), and a writer that was killed
// does not block the next one.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <string>

#include "core/io/file.h"
#include "core/io/folder_lock.h"
#include "core/io/npy.h"
#include "tests/cli_runner.h"
#include "tests/test_paths.h"

namespace sg {
namespace {

namespace fs = std::filesystem;
using testing::Q;
using testing::RunCli;

class RunFolder : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    root_ = new fs::path(testing::MakeTempDir("run-folder"));
    ASSERT_EQ(RunCli("synth --preset tiny --seed 4 --out " + Q(*root_ / "scene"), *root_).exit_code,
              0);
  }
  static void TearDownTestSuite() {
    fs::remove_all(*root_);
    delete root_;
  }
  // A private copy of the scene.
  static fs::path Scene(const std::string& name) {
    const fs::path to = *root_ / name;
    fs::remove_all(to);
    fs::copy(*root_ / "scene", to, fs::copy_options::recursive);
    return to;
  }
  static std::string Train(const fs::path& scene, const fs::path& run) {
    return "train --stage 1 --data " + Q(scene) + " --out " + Q(run) + " --set stage1.iterations=4";
  }
  // The command fails with one line naming `fragment`, and neither RUN nor its lock file exists.
  static void ExpectNothingWritten(const std::string& args, const fs::path& run,
                                   const std::string& fragment) {
    const testing::CliResult r = RunCli(args, *root_);
    EXPECT_NE(r.exit_code, 0) << args;
    EXPECT_NE(r.err.find(fragment), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(run)) << "the failed command wrote " << run;
    EXPECT_FALSE(fs::exists(FolderLock::LockFile(run))) << "the lock file was left";
  }
  static fs::path* root_;
};
fs::path* RunFolder::root_ = nullptr;

TEST_F(RunFolder, AMaskFileWithANegativeDimensionLeavesNothingInTheRun) {
  const fs::path scene = Scene("negative");
  const fs::path masks = scene / "language_features" / "frame_00002_s.npy";
  // A valid npy header (version 1.0, padded to 64 bytes) whose shape has a negative dimension.
  std::string header = "{'descr': '<f4', 'fortran_order': False, 'shape': (4, -48, 64), }";
  header.resize(64 - 10 - 1, ' ');
  header += '\n';
  const std::string bytes = std::string("\x93NUMPY\x01\x00", 8) +
                            std::string(1, static_cast<char>(header.size())) + '\0' + header;
  WriteFileAtomic(masks, bytes);
  ExpectNothingWritten(Train(scene, *root_ / "run_negative"), *root_ / "run_negative",
                       "frame_00002_s.npy");
}

TEST_F(RunFolder, AMaskIdBeyondTheFeatureRowsLeavesNothingInTheRun) {
  const fs::path scene = Scene("beyond");
  // Every view's features cut to one row, so the masks' ids 1 and above point past them; the
  // error comes while the training views' masks are read, after the scene itself loaded.
  for (const auto& e : fs::directory_iterator(scene / "language_features")) {
    if (e.path().string().find("_f.npy") == std::string::npos) continue;
    std::vector<float> v = ReadNpy(e.path()).ToFloat();
    v.resize(512);
    WriteNpy(e.path(), NpyArray::FromVector({1, 512}, v));
  }
  ExpectNothingWritten(Train(scene, *root_ / "run_beyond"), *root_ / "run_beyond",
                       "the _f file has 1 rows");
}

TEST_F(RunFolder, ASecondWriterStopsAtOnceNamingTheHolder) {
  const fs::path run = *root_ / "run_held";
  const FolderLock held(run, "the test");
  const testing::CliResult r = RunCli(Train(*root_ / "scene", run), *root_);
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("is being written by process " + std::to_string(getpid()) + " (the test)"),
            std::string::npos)
      << r.err;
  EXPECT_FALSE(fs::exists(run / "config.yaml"));
}

TEST_F(RunFolder, ALockLeftByAKilledWriterDoesNotBlockTheNextOne) {
  const fs::path run = *root_ / "run_killed";
  const pid_t child = fork();
  if (child == 0) {
    const FolderLock* held = new FolderLock(run, "killed writer");  // never released
    (void)held;
    _exit(0);  // as if killed: no destructor runs, the lock file stays
  }
  int status = 0;
  waitpid(child, &status, 0);
  ASSERT_TRUE(fs::exists(FolderLock::LockFile(run)));
  const testing::CliResult r = RunCli(Train(*root_ / "scene", run), *root_);
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(fs::exists(run / "checkpoints" / "stage1.ckpt"));
  EXPECT_TRUE(fs::exists(run / "stage1" / "config.yaml"));
  EXPECT_FALSE(fs::exists(FolderLock::LockFile(run))) << "released on exit";
}

}  // namespace
}  // namespace sg
