#include "experiments/pipeline/selection_export.h"

#include <filesystem>
#include <string>

#include "core/error.h"
#include "core/io/image.h"
#include "core/io/ply.h"
#include "core/model/anchor_model.h"
#include "core/model/stage1_renderer.h"
#include "core/raster_camera.h"
#include "experiments/pipeline/query.h"

namespace fs = std::filesystem;

namespace sg {

SelectionExport ExportSelection(const Dataset& d, const SuperGRun& run,
                                const std::vector<uint8_t>& keep, double alpha_threshold,
                                const fs::path& dir) {
  const int n = AnchorModel::Count(run.stage1);
  if (static_cast<int>(keep.size()) != n)
    throw Error("export", "one selection flag per anchor expected");
  if (d.train.empty()) throw Error(d.root, "has no training view to decode the Gaussians at");
  std::vector<uint8_t> rest(keep.size());
  for (size_t a = 0; a < keep.size(); ++a) rest[a] = keep[a] ? 0 : 1;
  const SuperGSet& g = run.superg;
  const std::vector<std::string> names = {"superg", "instance", "part"};
  const std::vector<std::vector<int>> labels = {g.superg_of_anchor, g.InstanceOfAnchor(),
                                                g.PartOfAnchor()};
  const View& reference = d.views[d.train.front()];
  const raster::RasterCamera at = ToRasterCamera(reference.camera, reference.pose);
  SelectionExport e;
  fs::create_directories(dir / "masks");
  const GaussianCloud object = NeuralGaussianCloud(run.stage1, at, {}, names, labels, &keep);
  const GaussianCloud others = NeuralGaussianCloud(run.stage1, at, {}, names, labels, &rest);
  WriteGaussianPly(dir / "object.ply", object);
  WriteGaussianPly(dir / "scene_without_object.ply", others);
  e.object_gaussians = static_cast<int>(object.size());
  e.rest_gaussians = static_cast<int>(others.size());
  for (const View& view : d.views) {
    const raster::RasterCamera camera = ToRasterCamera(view.camera, view.pose);
    const std::string stem = view.FileStem();
    WritePng(dir / "masks" / (stem + "_amodal.png"),
             SelectionMask(run.stage1, keep, camera, alpha_threshold) * 255);
    WritePng(dir / "masks" / (stem + "_visible.png"),
             VisibleSelectionMask(run.stage1, keep, camera, alpha_threshold) * 255);
    ++e.views;
  }
  return e;
}

}  // namespace sg
