// Click queries on Super-Gaussians (`supergseg click`): a pixel of a view selects the SuperG that
// contributes most to it (its Gaussians' blend weights there, read as the rasterizer's channel
// gradient of that pixel), and with it its instance or its part. The selection is rendered at every
// test view (cross-frame); an instance is shown with its parts in distinct colours, a part over its
// parent instance (cross-level). With ground truth, the selection's mask (alpha >
// query.alpha_threshold) is scored by IoU against the clicked object's or part's true mask.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "core/config/config.h"
#include "core/dataset.h"
#include "experiments/pipeline/stage2.h"

namespace sg {

struct ClickResult {
  std::string view, level;
  int x = 0, y = 0;
  int superg = -1, instance = -1, part = -1;
  std::vector<int> parts;            // the instance's parts (instance level) or the part alone
  std::vector<uint8_t> keep_anchor;  // the selection's anchors
  int truth = -1;                    // the ground-truth object or part under the pixel, -1 without
  struct ViewMask {
    std::string view;
    int pixels = 0;
    double iou = -1;  // against the true mask of `truth`
  };
  std::vector<ViewMask> views;
  double mean_iou = -1;
};

// `view` indexes dataset.views; `level` is "instance" or "part". Writes <view>.png per test view
// and click.json into `out`.
ClickResult Click(const Dataset& dataset, const SuperGRun& run, const Config& config, int view,
                  int x, int y, const std::string& level, const std::filesystem::path& out);

}  // namespace sg
