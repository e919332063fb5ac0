// Speed of the foundation's heavier steps: parsing SAM masks, building the mask hierarchy, and ray
// casting a synthetic view. Compare ratios within one run; timings on this machine are noisy.
#include <benchmark/benchmark.h>

#include <filesystem>

#include "core/io/langsplat.h"
#include "core/io/npy.h"
#include "core/mask_hierarchy.h"
#include "core/synthetic/clip_vocabulary.h"
#include "core/synthetic/ray_caster.h"
#include "core/synthetic/sam_simulator.h"
#include "experiments/benchmarks/bench_main.h"

namespace sg {
namespace {

struct Fixture {
  synthetic::SceneLayout layout;
  synthetic::RenderedView render;
  LanguageMasks masks;
  std::string npy_bytes;
  explicit Fixture(const std::string& preset) {
    const synthetic::Preset& p = synthetic::Presets().Require(preset, "bench");
    layout = synthetic::MakeSceneLayout(p, 0);
    render = synthetic::RenderView(layout, layout.views[0], 1);
    const TextFeatures& vocabulary = synthetic::ClipVocabulary();
    masks = synthetic::SimulateSam(layout, render, vocabulary,
                                   synthetic::ModalityGapDirection(vocabulary, 0), {}, 0);
    std::vector<float> ids;
    for (const cv::Mat& level : masks.levels)
      for (int k = 0; k < level.rows * level.cols; ++k)
        ids.push_back(static_cast<float>(level.ptr<int>()[k]));
    npy_bytes = EncodeNpy(NpyArray::FromVector({4, masks.height(), masks.width()}, ids));
  }
};

const Fixture& Get(const std::string& preset) {
  static const Fixture small("default"), large("large");
  return preset == "large" ? large : small;
}

void BM_ParseMaskNpy(benchmark::State& state, const std::string& preset) {
  const Fixture& f = Get(preset);
  for (auto _ : state) benchmark::DoNotOptimize(ParseNpy(f.npy_bytes, "bench"));
  state.SetBytesProcessed(state.iterations() * static_cast<int64_t>(f.npy_bytes.size()));
}

void BM_MaskHierarchy(benchmark::State& state, const std::string& preset) {
  const Fixture& f = Get(preset);
  const std::vector<cv::Mat> masks = MasksFromLevels(f.masks);
  for (auto _ : state) benchmark::DoNotOptimize(BuildMaskHierarchy(masks));
  state.counters["masks"] = static_cast<double>(masks.size());
}

void BM_RayCastView(benchmark::State& state, const std::string& preset) {
  const Fixture& f = Get(preset);
  for (auto _ : state)
    benchmark::DoNotOptimize(
        synthetic::RenderView(f.layout, f.layout.views[0], static_cast<int>(state.range(0))));
}

BENCHMARK_CAPTURE(BM_ParseMaskNpy, default_160x120, std::string("default"));
BENCHMARK_CAPTURE(BM_ParseMaskNpy, large_400x300, std::string("large"));
BENCHMARK_CAPTURE(BM_MaskHierarchy, default_160x120, std::string("default"));
BENCHMARK_CAPTURE(BM_MaskHierarchy, large_400x300, std::string("large"));
BENCHMARK_CAPTURE(BM_RayCastView, default_160x120, std::string("default"))
    ->Arg(1)
    ->Arg(3)
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_RayCastView, large_400x300, std::string("large"))
    ->Arg(2)
    ->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace sg

SG_BENCHMARK_MAIN()
