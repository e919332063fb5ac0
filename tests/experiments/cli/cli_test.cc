// The supergseg executable on good and bad input: bad input gives a non-zero exit, one clear line
// naming the file or option, and no output folder.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <functional>

#include "core/config/config.h"
#include "core/io/file.h"
#include "core/io/npy.h"
#include "tests/cli_runner.h"
#include "tests/test_paths.h"

namespace fs = std::filesystem;

namespace sg {
namespace {

using testing::CliResult;
using testing::RunCli;
using testing::TrainShortStagesTwoAndThree;

class Cli : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    root_ = new fs::path(testing::MakeTempDir("cli"));
    const CliResult r =
        RunCli("synth --preset tiny --seed 5 --out '" + (*root_ / "scene").string() + "'", *root_);
    ASSERT_EQ(r.exit_code, 0) << r.err;
  }
  static void TearDownTestSuite() {
    fs::remove_all(*root_);
    delete root_;
  }
  void SetUp() override {
    scratch_ = *root_ / ::testing::UnitTest::GetInstance()->current_test_info()->name();
    fs::create_directories(scratch_);
  }
  // A private copy of the tiny scene to break.
  fs::path CopyScene() {
    const fs::path copy = scratch_ / "scene";
    fs::copy(*root_ / "scene", copy, fs::copy_options::recursive);
    return copy;
  }
  // Expects failure with one line on stderr that contains every fragment, and nothing written at
  // `must_not_exist` (when given).
  void ExpectFailure(const std::string& args, const std::vector<std::string>& fragments,
                     const fs::path& must_not_exist = {}) {
    const CliResult r = RunCli(args, scratch_);
    EXPECT_NE(r.exit_code, 0) << args;
    std::string err = r.err;
    while (!err.empty() && err.back() == '\n') err.pop_back();
    EXPECT_EQ(err.find('\n'), std::string::npos) << "more than one line for " << args << ":\n"
                                                 << r.err;
    for (const std::string& f : fragments)
      EXPECT_NE(r.err.find(f), std::string::npos) << "'" << f << "' not in: " << r.err;
    if (!must_not_exist.empty()) {
      EXPECT_FALSE(fs::exists(must_not_exist)) << must_not_exist;
      for (const auto& e : fs::directory_iterator(must_not_exist.parent_path()))
        EXPECT_EQ(e.path().filename().string().find(".staging"), std::string::npos) << e.path();
    }
  }
  static std::string Q(const fs::path& p) { return testing::Q(p); }

  static fs::path* root_;
  fs::path scratch_;
};
fs::path* Cli::root_ = nullptr;

TEST_F(Cli, HelpListsCommandsAndEachCommandHasHelp) {
  const CliResult r = RunCli("--help", scratch_);
  EXPECT_EQ(r.exit_code, 0);
  for (const char* c : {"demo", "synth", "inspect", "plugins", "config", "train", "click", "query",
                        "eval", "table", "report"})
    EXPECT_NE(r.out.find(c), std::string::npos) << c;
  const CliResult s = RunCli("synth --help", scratch_);
  EXPECT_EQ(s.exit_code, 0);
  EXPECT_NE(s.out.find("--preset"), std::string::npos) << s.out;
  EXPECT_NE(RunCli("", scratch_).exit_code, 0);
}

TEST_F(Cli, InspectDescribesTheScene) {
  const CliResult r = RunCli("inspect --data " + Q(*root_ / "scene"), scratch_);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("8 train, 2 test"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("LERF labels: 2 frames"), std::string::npos) << r.out;
}

TEST_F(Cli, PluginsListsEveryRegistry) {
  const CliResult r = RunCli("plugins", scratch_);
  ASSERT_EQ(r.exit_code, 0);
  for (const char* name :
       {"photometric", "instance_contrastive", "hierarchical_contrastive", "learned", "kmeans",
        "vccs", "per_anchor", "registration", "tiny", "default", "large"})
    EXPECT_NE(r.out.find(name), std::string::npos) << name;
}

TEST_F(Cli, ConfigAppliesOverrides) {
  const CliResult r =
      RunCli("config --set stage2.num_superg=500 --set=query.tau_ins=0.7", scratch_);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("num_superg: 500"), std::string::npos);
  EXPECT_NE(r.out.find("tau_ins: 0.7"), std::string::npos);
}

TEST_F(Cli, DemoWritesARunFolder) {
  const fs::path run = scratch_ / "run";
  const CliResult r = RunCli("demo --preset tiny --out " + Q(run) +
                                 " --set stage1.iterations=20 --set stage2.iterations=5",
                             scratch_);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(fs::exists(run / "config.yaml"));
  EXPECT_TRUE(fs::exists(run / "checkpoints" / "stage1.ckpt"));
  EXPECT_TRUE(fs::exists(run / "stage1" / "metrics.json"));
  EXPECT_TRUE(fs::exists(run / "checkpoints" / "stage2.ckpt"));
  EXPECT_TRUE(fs::exists(run / "stage2" / "superg.ply"));
  // A click on the finished run, and clicks it refuses.
  const CliResult click =
      RunCli("click --run " + Q(run) + " --view 0 --pixel 32,24 --level part", scratch_);
  ASSERT_EQ(click.exit_code, 0) << click.err;
  EXPECT_NE(click.out.find("its parent instance"), std::string::npos) << click.out;
  EXPECT_TRUE(fs::exists(run / "clicks" / "view0_32_24_part" / "click.json"));
  const fs::path exported = scratch_ / "exported_part";
  const CliResult click_export = RunCli(
      "click --run " + Q(run) + " --view 0 --pixel 32,24 --level part --export " + Q(exported),
      scratch_);
  ASSERT_EQ(click_export.exit_code, 0) << click_export.err;
  EXPECT_NE(click_export.out.find("exported "), std::string::npos) << click_export.out;
  for (const char* f : {"object.ply", "scene_without_object.ply", "masks"})
    EXPECT_TRUE(fs::exists(exported / f)) << f;
  ExpectFailure("click --run " + Q(run) + " --view 0 --pixel 32 --level part", {"--pixel", "X,Y"});
  // Refused after its output folder is staged: neither the folder nor its staging copy remains.
  ExpectFailure("click --run " + Q(run) + " --view 0 --pixel 32,24 --level whole", {"--level"},
                run / "clicks" / "view0_32_24_whole");
  ExpectFailure("click --run " + Q(run) + " --view 99 --pixel 32,24 --level part", {"--view"},
                run / "clicks" / "view99_32_24_part");
  ExpectFailure("click --run " + Q(run) + " --view 0 --pixel 5000,24 --level part",
                {"--pixel", "outside"}, run / "clicks" / "view0_5000_24_part");
  EXPECT_NE(r.out.find("stage 1: "), std::string::npos) << r.out;
  EXPECT_TRUE(fs::exists(run / "summary.md"));
  EXPECT_TRUE(fs::exists(run / "report.html"));
  EXPECT_TRUE(fs::exists(run / "scene" / "sparse" / "0" / "images.txt"));
  EXPECT_FALSE(fs::is_empty(run / "previews"));
  EXPECT_NE(ReadFileBytes(run / "config.yaml").find("preset: tiny"), std::string::npos);
  // The run folder is not overwritten unless asked.
  ExpectFailure("demo --preset tiny --out " + Q(run), {"already exists"});
}

TEST_F(Cli, FailingCommandsLeaveNoOutputFolder) {
  const fs::path scene = *root_ / "scene";
  ExpectFailure(
      "train --stage 1 --data " + Q(scratch_ / "nowhere") + " --out " + Q(scratch_ / "run_no_data"),
      {"nowhere"}, scratch_ / "run_no_data");
  ExpectFailure("train --stage 1 --data " + Q(scene) + " --out " + Q(scratch_ / "run_bad_set") +
                    " --set stage1.iterations=many",
                {"stage1.iterations"}, scratch_ / "run_bad_set");
  ExpectFailure("demo --preset huge --out " + Q(scratch_ / "demo_bad_preset"), {"huge"},
                scratch_ / "demo_bad_preset");
  ExpectFailure("train --stage 1 --threads -1 --data " + Q(scene) + " --out " +
                    Q(scratch_ / "run_bad_threads"),
                {"--threads"}, scratch_ / "run_bad_threads");
}

TEST_F(Cli, TrainStage1ResumesAndRefusesToOverwrite) {
  const fs::path run = scratch_ / "train";
  const std::string base = "train --stage 1 --data " + Q(*root_ / "scene") + " --out " + Q(run) +
                           " --set stage1.iterations=12 --set stage1.checkpoint_every=6";
  const CliResult first = RunCli(base, scratch_);
  ASSERT_EQ(first.exit_code, 0) << first.err;
  EXPECT_NE(first.out.find("test PSNR"), std::string::npos) << first.out;
  EXPECT_NE(first.err.find("stage 1 12/12"), std::string::npos) << first.err;  // the progress line
  EXPECT_TRUE(fs::exists(run / "checkpoints" / "stage1_00000006.ckpt"));
  ExpectFailure(base, {"already holds a stage-1 run", "--resume"});
  // Resuming the finished run with more iterations continues it.
  const CliResult more =
      RunCli("train --stage 1 --out " + Q(run) + " --resume --set stage1.iterations=15", scratch_);
  ASSERT_EQ(more.exit_code, 0) << more.err;
  EXPECT_NE(more.out.find("resuming stage 1"), std::string::npos) << more.out;
  EXPECT_NE(more.out.find("after 15 iterations"), std::string::npos) << more.out;
  // The later stages, the query and the evaluation find the scene through the saved config.
  EXPECT_EQ(Config::FromFile(run / "config.yaml").GetString("scene.path"),
            fs::absolute(*root_ / "scene").string());
  TrainShortStagesTwoAndThree(run, scratch_);
  if (HasFatalFailure()) return;
  EXPECT_FALSE(fs::exists(run / "scene"));  // no synthetic scene generated in its place
  const CliResult query = RunCli("query --run " + Q(run) + " --text table --size 96x72", scratch_);
  ASSERT_EQ(query.exit_code, 0) << query.err;
  EXPECT_NE(query.out.find("ms mask at 96x72"), std::string::npos) << query.out;
  EXPECT_TRUE(fs::exists(run / "queries" / "table" / "query.json"));
  const fs::path exported = scratch_ / "exported_table";
  const CliResult query_export =
      RunCli("query --run " + Q(run) + " --text table --export " + Q(exported), scratch_);
  ASSERT_EQ(query_export.exit_code, 0) << query_export.err;
  EXPECT_TRUE(fs::exists(exported / "object.ply"));
  EXPECT_TRUE(fs::exists(exported / "scene_without_object.ply"));
  EXPECT_GT(std::distance(fs::directory_iterator(exported / "masks"), fs::directory_iterator()), 0);
  const CliResult eval = RunCli("eval --run " + Q(run) + " --protocol semantic", scratch_);
  ASSERT_EQ(eval.exit_code, 0) << eval.err;
  EXPECT_NE(eval.out.find("eval semantic: mIoU"), std::string::npos) << eval.out;
  EXPECT_TRUE(fs::exists(run / "eval" / "semantic" / "metrics.json"));
}

TEST_F(Cli, FitGaussiansThenRenderTheirPly) {
  const fs::path run = scratch_ / "fit", renders = scratch_ / "renders";
  const CliResult fit = RunCli("fit-gaussians --data " + Q(*root_ / "scene") + " --out " + Q(run) +
                                   " --set gaussians.iterations=60 --set gaussians.densify_from=20"
                                   " --set gaussians.densify_every=20",
                               scratch_);
  ASSERT_EQ(fit.exit_code, 0) << fit.err;
  EXPECT_NE(fit.out.find("mean test PSNR"), std::string::npos) << fit.out;
  EXPECT_TRUE(fs::exists(run / "point_cloud.ply"));
  EXPECT_TRUE(fs::exists(run / "config.yaml"));
  const CliResult render = RunCli("render --ply " + Q(run / "point_cloud.ply") + " --data " +
                                      Q(*root_ / "scene") + " --out " + Q(renders),
                                  scratch_);
  ASSERT_EQ(render.exit_code, 0) << render.err;
  EXPECT_TRUE(fs::exists(renders / "psnr.json"));
  EXPECT_TRUE(fs::exists(renders / "frame_00003.png"));
}

}  // namespace
}  // namespace sg
