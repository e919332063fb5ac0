#include "tests/test_paths.h"

#include <unistd.h>

#include <cstdlib>
#include <random>

namespace sg::testing {

std::filesystem::path SourceDir() { return SG_SOURCE_DIR; }
std::filesystem::path FixtureDir() { return SourceDir() / "tests" / "data"; }

std::filesystem::path SharedDataDir() {
  if (const char* env = std::getenv("SG_SHARED_DATA")) {
    if (std::filesystem::is_directory(env)) return env;
    return {};
  }
  const std::filesystem::path dir = SG_SHARED_DATA_DEFAULT;
  return std::filesystem::is_directory(dir) ? std::filesystem::canonical(dir)
                                            : std::filesystem::path();
}

std::filesystem::path CliPath() { return SG_CLI_PATH; }

std::filesystem::path MakeTempDir(const std::string& tag) {
  std::random_device rd;
  const auto dir =
      std::filesystem::temp_directory_path() /
      ("sg_test_" + tag + "_" + std::to_string(::getpid()) + "_" + std::to_string(rd()));
  std::filesystem::create_directories(dir);
  return dir;
}

}  // namespace sg::testing
