#include "core/io/folder_lock.h"

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>

#include "tests/expect_error.h"
#include "tests/test_paths.h"

namespace sg {
namespace {

namespace fs = std::filesystem;

TEST(FolderLock, OneHolderAtATimeNamedByPidAndCommand) {
  const fs::path dir = testing::MakeTempDir("folder-lock");
  const fs::path run = dir / "not" / "yet" / "run";
  {
    const FolderLock first(run, "supergseg train");
    EXPECT_TRUE(fs::exists(FolderLock::LockFile(run)));
    EXPECT_FALSE(fs::exists(run)) << "the lock lives beside the folder, not in it";
    testing::ExpectError([&] { FolderLock second(run, "other"); }, run.string(),
                         "is being written by process " + std::to_string(getpid()),
                         "(supergseg train)");
  }
  EXPECT_FALSE(fs::exists(FolderLock::LockFile(run)));
  EXPECT_FALSE(fs::exists(dir / "not")) << "parents it made are removed with the lock";
  const FolderLock again(run, "again");  // released, so free
  fs::remove_all(dir);
}

TEST(FolderLock, TheKernelReleasesTheHoldOfADeadProcess) {
  const fs::path dir = testing::MakeTempDir("folder-lock-dead");
  const fs::path run = dir / "run";
  const pid_t child = fork();
  if (child == 0) {
    new FolderLock(run, "dies holding it");
    _exit(0);
  }
  int status = 0;
  waitpid(child, &status, 0);
  ASSERT_TRUE(fs::exists(FolderLock::LockFile(run)));
  EXPECT_NO_THROW(FolderLock(run, "next"));
  fs::remove_all(dir);
}

TEST(FolderLock, AFolderWithATrailingSlashIsTheSameFolder) {
  EXPECT_EQ(FolderLock::LockFile("/tmp/a/run/"), FolderLock::LockFile("/tmp/a/run"));
  EXPECT_EQ(FolderLock::LockFile("/tmp/a/run"), fs::path("/tmp/a/.run.lock"));
}

}  // namespace
}  // namespace sg
