// Whole-file reads and crash-safe writes. Every writer of the project goes through WriteFileAtomic
// (temp file in the same folder, then rename), so a reader never sees a half-written file.
#pragma once

#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

namespace sg {

std::string ReadFileBytes(const std::filesystem::path& path);
void WriteFileAtomic(const std::filesystem::path& path, std::string_view bytes);

// A folder that appears under its final name only when Commit() is called: files are written into a
// hidden sibling staging folder, which is removed if the object dies uncommitted (an exception).
class StagedDirectory {
 public:
  explicit StagedDirectory(std::filesystem::path final_path, bool overwrite = false);
  ~StagedDirectory();
  StagedDirectory(const StagedDirectory&) = delete;
  StagedDirectory& operator=(const StagedDirectory&) = delete;

  const std::filesystem::path& path() const { return staging_; }
  const std::filesystem::path& final_path() const { return final_; }
  void Commit();

 private:
  std::filesystem::path final_;
  std::filesystem::path staging_;
  std::vector<std::filesystem::path> created_parents_;  // innermost first
  bool overwrite_;
  bool committed_ = false;
};

}  // namespace sg
