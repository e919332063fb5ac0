// Where tests find data: the project's own fixtures, and the shared real data, which a user's clone
// does not have (tests that need it skip with a visible message).
#pragma once

#include <filesystem>
#include <string>

namespace sg::testing {

std::filesystem::path SourceDir();
std::filesystem::path FixtureDir();  // tests/data
// ../shared/data beside the project, or $SG_SHARED_DATA; empty when neither exists.
std::filesystem::path SharedDataDir();
std::filesystem::path CliPath();  // the built supergseg executable
// A fresh empty folder under the system temp folder; tests remove what they make.
std::filesystem::path MakeTempDir(const std::string& tag);

}  // namespace sg::testing

// Skips the current test with a visible message when the shared data folder is absent.
#define SG_REQUIRE_SHARED_DATA(var)                                          \
  const std::filesystem::path var = ::sg::testing::SharedDataDir();          \
  if (var.empty())                                                           \
  GTEST_SKIP() << "shared data (../shared/data or $SG_SHARED_DATA) absent; " \
                  "skipping test on real data"
