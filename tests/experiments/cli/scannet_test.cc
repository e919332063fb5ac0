// ScanNet end to end through the executable: `synth --layout scannet` writes the tiny scene as
// ScanNet's exported frames, `inspect` reads it (skipping the lost-tracking frame), the three
// stages train briefly, and both ScanNet protocols write finite metrics.
#include <gtest/gtest.h>

#include <cmath>
#include <nlohmann/json.hpp>

#include "core/io/file.h"
#include "core/io/json_file.h"
#include "tests/cli_runner.h"
#include "tests/test_paths.h"

namespace fs = std::filesystem;

namespace sg {
namespace {

using testing::CliResult;
using testing::Q;
using testing::RunCli;
using testing::TrainShortStagesTwoAndThree;

void ExpectFiniteMetrics(const fs::path& file) {
  const nlohmann::json j = ReadJsonFile(file);
  for (const char* key : {"miou", "macc", "seconds_per_query"}) {
    ASSERT_TRUE(j.contains(key) && j[key].is_number()) << key << " in " << file;
    EXPECT_TRUE(std::isfinite(j[key].get<double>())) << key << " in " << file;
  }
  EXPECT_GT(j["classes"].size(), 0u) << file;
}

TEST(ScanNetCli, SynthTrainAndEvaluateBothProtocols) {
  const fs::path root = testing::MakeTempDir("scannet_cli");
  const fs::path scene = root / "scene0000_00", run = root / "run";
  const CliResult synth =
      RunCli("synth --preset tiny --seed 3 --layout scannet --out " + Q(scene), root);
  ASSERT_EQ(synth.exit_code, 0) << synth.err;
  for (const char* f :
       {"color/0.jpg", "depth/0.png", "pose/20.txt", "intrinsic/intrinsic_color.txt",
        "label-filt/0.png", "scannetv2-labels.combined.tsv", "scene0000_00_vh_clean_2.ply",
        "scene0000_00_vh_clean_2.labels.ply", "language_features/0_s.npy", "text_features.json",
        "pose/1.txt"})
    EXPECT_TRUE(fs::exists(scene / f)) << f;

  const CliResult inspect = RunCli("inspect --data " + Q(scene), root);
  ASSERT_EQ(inspect.exit_code, 0) << inspect.err;
  EXPECT_NE(inspect.out.find("(scannet)"), std::string::npos) << inspect.out;
  EXPECT_NE(inspect.out.find("8 train, 2 test"), std::string::npos) << inspect.out;
  EXPECT_NE(inspect.err.find("pose/1.txt"), std::string::npos) << inspect.err;

  const CliResult one = RunCli(
      "train --stage 1 --data " + Q(scene) + " --out " + Q(run) + " --set stage1.iterations=12",
      root);
  ASSERT_EQ(one.exit_code, 0) << one.err;
  TrainShortStagesTwoAndThree(run, root);
  if (HasFatalFailure()) return;

  const CliResult eval2d = RunCli("eval --run " + Q(run) + " --protocol scannet", root);
  ASSERT_EQ(eval2d.exit_code, 0) << eval2d.err;
  EXPECT_NE(eval2d.out.find("eval scannet: mIoU"), std::string::npos) << eval2d.out;
  ExpectFiniteMetrics(run / "eval" / "scannet" / "metrics.json");
  EXPECT_TRUE(fs::exists(run / "eval" / "scannet" / "results.md"));

  const CliResult eval3d = RunCli("eval --run " + Q(run) + " --protocol scannet-3d", root);
  ASSERT_EQ(eval3d.exit_code, 0) << eval3d.err;
  EXPECT_NE(eval3d.out.find("10 classes: mIoU"), std::string::npos) << eval3d.out;
  const fs::path metrics3d = run / "eval" / "scannet-3d" / "metrics.json";
  ExpectFiniteMetrics(metrics3d);
  const nlohmann::json j = ReadJsonFile(metrics3d);
  ASSERT_EQ(j["subsets"].size(), 3u);
  for (const auto& s : j["subsets"]) EXPECT_TRUE(std::isfinite(s["miou"].get<double>()));
  EXPECT_TRUE(fs::exists(run / "eval" / "scannet-3d" / "vertex_classes.ply"));
  const CliResult report = RunCli("report --run " + Q(run), root);
  ASSERT_EQ(report.exit_code, 0) << report.err;
  const std::string md = ReadFileBytes(run / "report.md");
  EXPECT_NE(md.find("ScanNet 2D (20 classes)"), std::string::npos);
  EXPECT_NE(md.find("ScanNet 3D (10 classes)"), std::string::npos);

  // An unknown layout is one line naming the flag, and writes nothing.
  const CliResult bad =
      RunCli("synth --preset tiny --layout colmap --out " + Q(root / "bad"), root);
  EXPECT_NE(bad.exit_code, 0);
  EXPECT_NE(bad.err.find("--layout"), std::string::npos) << bad.err;
  EXPECT_FALSE(fs::exists(root / "bad"));
  fs::remove_all(root);
}

}  // namespace
}  // namespace sg
