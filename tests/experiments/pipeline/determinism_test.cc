// The same seed and config give bit-identical checkpoints of all three stages with 1 and 2
// threads: every parallel loop combines its partial results in a fixed order.
#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <cstring>

#include "core/dataset.h"
#include "core/io/checkpoint.h"
#include "core/synthetic/scene_writer.h"
#include "experiments/pipeline/stage1.h"
#include "experiments/pipeline/stage2.h"
#include "experiments/pipeline/stage3.h"
#include "tests/short_stage1.h"
#include "tests/test_paths.h"

namespace fs = std::filesystem;

namespace sg {
namespace {

void TrainAllStages(const Dataset& d, const fs::path& run, int threads) {
  const tbb::global_control limit(tbb::global_control::max_allowed_parallelism, threads);
  // Anchor growing and pruning inside the run, so their statistics are covered too.
  Config c = testing::ShortStage1(40);
  c.Set("stage2.num_superg", "30", "test");
  c.Set("stage2.iterations", "20", "test");
  c.Set("stage3.iterations", "20", "test");
  c.Set("stage3.init", "registration", "test");
  c.Set("stage3.init_iterations", "10", "test");
  Stage1Options quiet;
  quiet.show_progress = false;
  TrainStage1(d, c, run, quiet);
  TrainStage2(d, c, run);
  TrainStage3(d, c, run);
}

TEST(Determinism, CheckpointsAreBitIdenticalWithOneAndTwoThreads) {
  const fs::path root = testing::MakeTempDir("determinism");
  synthetic::SynthOptions synth;
  synth.preset = "tiny";
  synthetic::GenerateSyntheticScene(root / "scene", synth);
  const Dataset d = LoadDataset(root / "scene");
  TrainAllStages(d, root / "one", 1);
  TrainAllStages(d, root / "two", 2);
  for (const char* stage : {"stage1.ckpt", "stage2.ckpt", "stage3.ckpt"}) {
    ParameterStore a, b;
    ReadCheckpoint(root / "one" / "checkpoints" / stage, &a);
    ReadCheckpoint(root / "two" / "checkpoints" / stage, &b);
    ASSERT_EQ(a.NumTensors(), b.NumTensors()) << stage;
    ASSERT_GT(a.NumTensors(), 0) << stage;
    for (int t = 0; t < a.NumTensors(); ++t) {
      const TensorView x = a.Get(t), y = b.Get(t);
      ASSERT_EQ(a.Name(t), b.Name(t));
      ASSERT_EQ(x.size(), y.size()) << stage << " " << a.Name(t);
      EXPECT_EQ(std::memcmp(x.data, y.data, sizeof(double) * x.size()), 0)
          << stage << " " << a.Name(t);
    }
  }
  fs::remove_all(root);
}

}  // namespace
}  // namespace sg
