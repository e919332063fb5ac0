#include "core/io/folder_lock.h"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include "core/error.h"

namespace fs = std::filesystem;

namespace sg {
namespace {

std::string Holder(int fd) {
  char text[512] = {};
  const ssize_t n = pread(fd, text, sizeof(text) - 1, 0);
  std::string holder(text, n > 0 ? static_cast<size_t>(n) : 0);
  const size_t newline = holder.find('\n');
  if (newline == std::string::npos) return "another process";
  std::string command = holder.substr(newline + 1);
  while (!command.empty() && command.back() == '\n') command.pop_back();
  return "process " + holder.substr(0, newline) + (command.empty() ? "" : " (" + command + ")");
}

}  // namespace

fs::path FolderLock::LockFile(const fs::path& folder) {
  const fs::path normal = fs::absolute(folder).lexically_normal();
  const fs::path name = normal.has_filename() ? normal.filename() : normal.parent_path().filename();
  const fs::path parent =
      normal.has_filename() ? normal.parent_path() : normal.parent_path().parent_path();
  return parent / ("." + name.string() + ".lock");
}

FolderLock::FolderLock(const fs::path& folder, const std::string& command)
    : file_(LockFile(folder)) {
  std::error_code ec;
  for (fs::path p = file_.parent_path(); !p.empty() && !fs::exists(p, ec); p = p.parent_path()) {
    created_parents_.push_back(p);
    if (p == p.parent_path()) break;
  }
  fs::create_directories(file_.parent_path(), ec);
  if (ec) throw Error(file_.parent_path(), "cannot create folder: " + ec.message());
  // The file may be unlinked by the holder between our open and our flock: then the hold is on a
  // file no one else sees, so it is taken again on the file at the path.
  for (int attempt = 0; attempt < 8; ++attempt) {
    fd_ = open(file_.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
    if (fd_ < 0) throw Error(file_, std::string("cannot open lock file: ") + std::strerror(errno));
    if (flock(fd_, LOCK_EX | LOCK_NB) != 0) {
      const std::string holder = Holder(fd_);
      close(fd_);
      fd_ = -1;
      throw Error(folder, "is being written by " + holder +
                              "; wait for it to finish or choose another --out");
    }
    struct stat held {
    }, at_path{};
    if (fstat(fd_, &held) == 0 && stat(file_.c_str(), &at_path) == 0 &&
        held.st_ino == at_path.st_ino && held.st_dev == at_path.st_dev) {
      const std::string text = std::to_string(getpid()) + "\n" + command + "\n";
      if (ftruncate(fd_, 0) != 0 || pwrite(fd_, text.data(), text.size(), 0) < 0)
        throw Error(file_, std::string("cannot write lock file: ") + std::strerror(errno));
      return;
    }
    close(fd_);
    fd_ = -1;
  }
  throw Error(file_, "lock file keeps being replaced");
}

FolderLock::~FolderLock() {
  if (fd_ >= 0) {
    unlink(file_.c_str());  // while held, so no other writer holds this file
    close(fd_);
  }
  std::error_code ec;
  for (const fs::path& p : created_parents_)
    if (fs::is_empty(p, ec)) fs::remove(p, ec);
}

}  // namespace sg
