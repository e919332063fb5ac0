#include "experiments/pipeline/click.h"

#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "core/io/file.h"
#include "core/io/image.h"
#include "core/model/anchor_model.h"
#include "core/model/stage1_renderer.h"
#include "core/model/superg_weights.h"
#include "core/raster_camera.h"
#include "core/visualize.h"
#include "experiments/pipeline/query.h"

namespace fs = std::filesystem;

namespace sg {
namespace {

cv::Mat TrueIds(const Dataset& d, const View& view, const std::string& kind) {
  const fs::path file = d.root / "gt" / (view.name + "_" + kind + ".png");
  if (!fs::exists(file)) return {};
  cv::Mat ids = ReadLabelImage(file) - 1;
  if (ids.cols != view.camera.width || ids.rows != view.camera.height)
    cv::resize(ids, ids, cv::Size(view.camera.width, view.camera.height), 0, 0, cv::INTER_NEAREST);
  return ids;
}

}  // namespace

ClickResult Click(const Dataset& d, const SuperGRun& run, const Config& config, int view_index,
                  int x, int y, const std::string& level, const fs::path& out_dir) {
  if (level != "instance" && level != "part")
    throw Error("--level", "must be instance or part, got '" + level + "'");
  if (view_index < 0 || view_index >= static_cast<int>(d.views.size()))
    throw Error("--view", "must be in 0.." + std::to_string(d.views.size() - 1) + ", got " +
                              std::to_string(view_index));
  const View& clicked = d.views[view_index];
  if (x < 0 || y < 0 || x >= clicked.camera.width || y >= clicked.camera.height)
    throw Error("--pixel", "(" + std::to_string(x) + ", " + std::to_string(y) +
                               ") is outside the " + std::to_string(clicked.camera.width) + "x" +
                               std::to_string(clicked.camera.height) + " view");
  const SuperGSet& s = run.superg;
  ClickResult result;
  result.view = clicked.name;
  result.level = level;
  result.x = x;
  result.y = y;
  // The SuperG with the largest blend weight at the pixel (as the viewer's pick buffers).
  cv::Mat pixel = cv::Mat::zeros(clicked.camera.height, clicked.camera.width, CV_8U);
  pixel.at<uint8_t>(y, x) = 1;
  const SuperGWeights w =
      RenderSuperGWeights(run.stage1, AnchorAssociation::Hard(s.superg_of_anchor), s.num_superg,
                          ToRasterCamera(clicked.camera, clicked.pose), pixel);
  const int best = w.rows() > 0 ? w.Strongest(0) : -1;
  if (best < 0)
    throw Error("--pixel",
                "no Gaussian is drawn at (" + std::to_string(x) + ", " + std::to_string(y) + ")");
  result.superg = best;
  result.instance = s.instance_of_superg[best];
  result.part = s.part_of_superg[best];
  std::vector<uint8_t> keep(s.superg_of_anchor.size(), 0), parent(s.superg_of_anchor.size(), 0);
  for (size_t i = 0; i < keep.size(); ++i) {
    const int j = s.superg_of_anchor[i];
    parent[i] = s.instance_of_superg[j] == result.instance;
    keep[i] = level == "instance" ? parent[i] : s.part_of_superg[j] == result.part;
  }
  for (int j = 0; j < s.num_superg; ++j)
    if (s.instance_of_superg[j] == result.instance &&
        (level == "instance" || s.part_of_superg[j] == result.part) &&
        std::find(result.parts.begin(), result.parts.end(), s.part_of_superg[j]) ==
            result.parts.end())
      result.parts.push_back(s.part_of_superg[j]);
  const std::string kind = level == "instance" ? "instance" : "part";
  if (const cv::Mat ids = TrueIds(d, clicked, kind); !ids.empty()) result.truth = ids.at<int>(y, x);

  const float* background = d.background.data();
  const double threshold = QueryOptions::FromConfig(config).alpha_threshold;
  std::vector<cv::Vec3f> by_part(s.superg_of_anchor.size());
  for (size_t i = 0; i < by_part.size(); ++i)
    by_part[i] = IdColor(s.part_of_superg[s.superg_of_anchor[i]]);
  double iou_sum = 0;
  int scored = 0;
  for (int v : d.EvaluationViews()) {
    const View& view = d.views[v];
    const raster::RasterCamera camera = ToRasterCamera(view.camera, view.pose);
    cv::Mat alpha, parent_alpha;
    const cv::Mat colours =
        RenderAnchorColours(run.stage1, camera, by_part, background, &keep, &alpha);
    RenderAnchorColours(run.stage1, camera, by_part, background, &parent, &parent_alpha);
    const cv::Mat mask = alpha > threshold, parent_mask = parent_alpha > threshold;
    cv::Mat shown = view.rgb * 0.5;
    if (level == "part") shown = OverlayMask(shown, parent_mask, {0.3f, 0.3f, 1.0f}, 0.35f);
    colours.copyTo(shown, mask);
    ClickResult::ViewMask m;
    m.view = view.name;
    m.pixels = cv::countNonZero(mask);
    if (result.truth >= 0) {
      const cv::Mat truth = TrueIds(d, view, kind) == result.truth;
      const int both = cv::countNonZero(truth & mask), either = cv::countNonZero(truth | mask);
      if (either > 0) {
        m.iou = double(both) / either;
        iou_sum += m.iou;
        ++scored;
      }
    }
    result.views.push_back(m);
    WritePng(out_dir / (view.FileStem() + ".png"), TileImages({view.rgb, shown}, 2));
  }
  if (scored) result.mean_iou = iou_sum / scored;
  nlohmann::json views = nlohmann::json::array();
  for (const auto& m : result.views)
    views.push_back({{"view", m.view}, {"pixels", m.pixels}, {"iou", m.iou}});
  const nlohmann::json j{{"view", result.view},
                         {"pixel", {x, y}},
                         {"level", level},
                         {"superg", result.superg},
                         {"instance", result.instance},
                         {"part", result.part},
                         {"parts", result.parts},
                         {"truth", result.truth},
                         {"mean_iou", result.mean_iou},
                         {"views", views}};
  WriteFileAtomic(out_dir / "click.json", j.dump(2) + "\n");
  result.keep_anchor = std::move(keep);
  return result;
}

}  // namespace sg
