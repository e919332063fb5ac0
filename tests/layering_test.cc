// The layers run one way: rasterizer/ -> core/ -> losses/, clustering/ -> experiments/. This reads
// every source file's project includes and fails on one that reaches a folder above its own (the
// top-level CMakeLists.txt checks the same of the libraries' links).
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <regex>
#include <set>
#include <string>

#include "tests/test_paths.h"

namespace sg {
namespace {

namespace fs = std::filesystem;

// The folders each top-level folder may include from (its own included).
const std::map<std::string, std::set<std::string>>& Allowed() {
  static const std::map<std::string, std::set<std::string>> allowed = {
      {"rasterizer", {"rasterizer"}},
      {"core", {"rasterizer", "core"}},
      {"losses", {"rasterizer", "core", "losses"}},
      {"clustering", {"rasterizer", "core", "losses", "clustering"}},
      {"experiments", {"rasterizer", "core", "losses", "clustering", "experiments"}},
  };
  return allowed;
}

// "folder/file.h: includes above/x.h" for every include of `file` outside what `folder` may use.
std::vector<std::string> UpwardIncludes(const fs::path& file, const std::string& folder) {
  static const std::regex include(R"re(^\s*#\s*include\s*"([a-z_]+)/[^"]+")re");
  std::vector<std::string> found;
  std::ifstream in(file);
  std::string line;
  std::smatch m;
  while (std::getline(in, line))
    if (std::regex_search(line, m, include) && Allowed().count(m[1]) &&
        !Allowed().at(folder).count(m[1]))
      found.push_back(fs::relative(file, testing::SourceDir()).string() + ": " + line);
  return found;
}

TEST(Layering, NoSourceIncludesAFolderAboveItsOwn) {
  int files = 0;
  std::vector<std::string> upward;
  for (const auto& [folder, unused] : Allowed()) {
    for (const auto& e : fs::recursive_directory_iterator(testing::SourceDir() / folder)) {
      const std::string ext = e.path().extension().string();
      if (ext != ".h" && ext != ".cc") continue;
      ++files;
      for (const std::string& u : UpwardIncludes(e.path(), folder)) upward.push_back(u);
    }
  }
  EXPECT_GT(files, 100);  // the tree was found
  for (const std::string& u : upward) ADD_FAILURE() << u;
}

TEST(Layering, TheCheckSeesAnUpwardInclude) {
  const fs::path dir = testing::MakeTempDir("layering");
  std::ofstream(dir / "x.h")
      << "#include \"core/error.h\"\n#include \"experiments/pipeline/stage1.h\"\n";
  EXPECT_EQ(UpwardIncludes(dir / "x.h", "core").size(), 1u);
  EXPECT_EQ(UpwardIncludes(dir / "x.h", "experiments").size(), 0u);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace sg
