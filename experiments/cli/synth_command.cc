#include <iostream>

#include "core/error.h"
#include "core/progress.h"
#include "core/synthetic/scene_writer.h"
#include "experiments/cli/command.h"
#include "experiments/cli/flags.h"

namespace sg::cli {

int RunSynth(const Invocation&) {
  if (FLAGS_out.empty()) throw Error("--out", "required: the folder to write the scene into");
  if (FLAGS_seed < 0) throw Error("--seed", "must be non-negative");
  synthetic::SynthOptions options;
  options.preset = FLAGS_preset;
  options.layout = FLAGS_layout;
  options.seed = static_cast<uint64_t>(FLAGS_seed);
  options.overwrite = FLAGS_overwrite;
  Progress progress("synth: rendering view");
  options.progress = [&](int done, int total) { progress.Update(done, total); };
  const synthetic::SynthSummary s = synthetic::GenerateSyntheticScene(FLAGS_out, options);
  std::cout << "wrote " << s.scene.string() << ": " << s.train_views << " train + " << s.test_views
            << " test views at " << s.width << "x" << s.height << ", " << s.objects
            << " objects and " << s.stuff << " stuff classes (" << s.parts << " parts), " << s.masks
            << " SAM masks, " << s.points << " seed points\n";
  if (options.layout == "scannet")
    std::cout << "ScanNet layout: frames with index % 20 == 0 train, frame 1 has a lost-tracking "
                 "pose; train with --data "
              << s.scene.string() << "\n";
  if (!s.labels.empty())
    std::cout << "LERF-OVS release layout: labels in "
              << (s.scene / s.labels).lexically_normal().string() << "; train with --data "
              << s.scene.string() << "\n";
  return 0;
}

}  // namespace sg::cli
