// A folder held by one writer at a time. The hold is an exclusive flock(2) on a hidden file beside
// the folder (".<name>.lock" in its parent), so it works before the folder exists and for folders
// written through a staging folder. The kernel releases the flock when the process ends, however
// it ends, so a lock file left by a killed process does not block the next writer; the file holds
// the holder's pid and command so that a second writer can name it.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

namespace sg {

class FolderLock {
 public:
  // Takes the hold at once or throws an Error naming `folder` and the holder's pid and command.
  FolderLock(const std::filesystem::path& folder, const std::string& command);
  ~FolderLock();  // releases it, removing the lock file and any parent folder it created
  FolderLock(const FolderLock&) = delete;
  FolderLock& operator=(const FolderLock&) = delete;

  static std::filesystem::path LockFile(const std::filesystem::path& folder);

 private:
  std::filesystem::path file_;
  int fd_ = -1;
  std::vector<std::filesystem::path> created_parents_;  // innermost first
};

}  // namespace sg
