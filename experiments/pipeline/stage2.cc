#include "experiments/pipeline/stage2.h"

#include <chrono>
#include <iomanip>
#include <iostream>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>

#include "clustering/purity.h"
#include "core/error.h"
#include "core/eval/anchor_labels.h"
#include "core/eval/feature_grouping.h"
#include "core/io/checkpoint.h"
#include "core/io/file.h"
#include "core/io/image.h"
#include "core/io/ply.h"
#include "core/model/anchor_model.h"
#include "core/model/stage1_renderer.h"
#include "core/optim/training_loop.h"
#include "core/visualize.h"
#include "experiments/pipeline/fit_gaussians.h"
#include "experiments/pipeline/phase_report.h"
#include "experiments/pipeline/run_folder.h"
#include "experiments/pipeline/stage1.h"

namespace fs = std::filesystem;

namespace sg {
namespace {

std::vector<cv::Vec3f> ColoursOf(const std::vector<int>& labels) {
  std::vector<cv::Vec3f> c;
  for (int l : labels) c.push_back(IdColor(l));
  return c;
}

}  // namespace

fs::path Stage2CheckpointPath(const fs::path& run) { return CheckpointPath(run, 2); }

AnchorFeatures ClusteringInputs(const ParameterStore& stage1, const std::string& features,
                                const AnchorSegmentation& segmentation) {
  AnchorFeatures a;
  a.positions = TensorAsFloat(stage1.Get(AnchorModel::kPosition));
  a.geometry = TensorAsFloat(stage1.Get(AnchorModel::kFeature));
  if (features == "xyz_geometry") {
    a.segmentation.resize(a.positions.rows(), 0);
  } else if (features == "all") {
    a.segmentation = TensorAsFloat(stage1.Get(AnchorModel::kSegmentation));
  } else {
    if (features == "plus_instance")
      a.segmentation = segmentation.instance;
    else if (features == "plus_hierarchical")
      a.segmentation = segmentation.hierarchical;
    else if (features == "instance_hierarchical") {
      a.segmentation.resize(a.positions.rows(),
                            segmentation.instance.cols() + segmentation.hierarchical.cols());
      a.segmentation << segmentation.instance, segmentation.hierarchical;
    } else
      throw Error("stage2.features", "unknown choice '" + features + "'");
  }
  return a;
}

void LoadSuperGRun(const fs::path& run, SuperGRun* out) {
  for (const fs::path& p : {Stage1CheckpointPath(run), Stage2CheckpointPath(run)})
    if (!fs::exists(p)) throw Error(p, "missing: train the earlier stages first");
  const CheckpointInfo one = ReadCheckpoint(Stage1CheckpointPath(run), &out->stage1);
  const CheckpointInfo two = ReadCheckpoint(Stage2CheckpointPath(run), &out->stage2);
  if (one.stage != 1) throw Error(Stage1CheckpointPath(run), "is not a stage-1 checkpoint");
  if (two.stage != 2) throw Error(Stage2CheckpointPath(run), "is not a stage-2 checkpoint");
  out->superg = ReadSuperGSet(out->stage2, out->stage1);
}

Stage2Result TrainStage2(const Dataset& d, const Config& config, const fs::path& run,
                         const StageRunOptions& options) {
  const auto start = std::chrono::steady_clock::now();
  const fs::path checkpoint1 = Stage1CheckpointPath(run);
  if (!fs::exists(checkpoint1))
    throw Error(checkpoint1, "missing: run `supergseg train --stage 1` first");
  ParameterStore stage1;
  if (ReadCheckpoint(checkpoint1, &stage1).stage != 1)
    throw Error(checkpoint1, "is not a stage-1 checkpoint");

  Stage2Result result;
  result.clustering = config.GetString("stage2.clustering");
  std::vector<raster::RasterCamera> cameras;
  for (int v : d.train) cameras.push_back(ToRasterCamera(d.views[v].camera, d.views[v].pose));
  const AnchorSegmentation features = LiftAnchorSegmentation(stage1, cameras);
  const AnchorFeatures inputs =
      ClusteringInputs(stage1, config.GetString("stage2.features"), features);
  result.anchors = inputs.size();
  std::unique_ptr<ClusteringMethod> method =
      ClusteringMethods().Require(result.clustering, "stage2.clustering")(config);
  method->SetCheckpoints(StageLoopCheckpoints(run, 2, config, options));
  const auto cluster_start = std::chrono::steady_clock::now();
  PhaseProfile phases;  // of the learned clustering's training steps
  std::optional<ActivePhaseProfile> profiling(&phases);
  const SuperGAssignment assignment =
      method->Cluster(inputs, static_cast<int>(config.GetInt("stage2.num_superg")));
  profiling.reset();
  if (options.stopped_early(config.GetInt("stage2.iterations"))) {
    result.stopped_early = true;
    return result;
  }
  const int64_t steps = phases.Calls(kTrainingStepPhase);
  result.clustering_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - cluster_start).count();

  SuperGSet superg =
      MakeSuperGSet(assignment.superg_of_anchor, assignment.num_superg, inputs.positions, features);
  if (!assignment.association.superg.empty()) {
    assignment.association.Check(result.anchors, superg.num_superg, "stage 2 association");
    superg.association = assignment.association;
    superg.soft = true;
  }
  const GroupingOptions grouping = GroupingOptions::FromConfig(config);
  GroupSuperGs(&superg, grouping);
  result.superg = superg.num_superg;
  result.instances = superg.num_instances;
  result.parts = superg.num_parts;

  // Checkpoint 2: the assignment and groups, and the network when the method learned one.
  ParameterStore stage2;
  AddSuperGTensors(superg, features, &stage2);
  if (const ParameterStore* learned = method->parameters())
    for (int t = 0; t < learned->NumTensors(); ++t) {
      const TensorView v = learned->Get(t);
      stage2.Add(learned->Name(t), v.rows, v.cols, std::vector<double>(v.data, v.data + v.size()));
    }
  CheckpointInfo info = StageCheckpointInfo(2, config.GetInt("stage2.iterations"), config);
  info.metadata["clustering"] = result.clustering;
  WriteCheckpoint(Stage2CheckpointPath(run), info, stage2);

  // Scores against the ground truth, pictures and PLYs.
  const std::vector<int> truth = AnchorGroundTruth(d, stage1, "instance");
  if (!truth.empty()) {
    std::vector<int> a, b;
    const std::vector<int> predicted = superg.InstanceOfAnchor();
    for (size_t i = 0; i < truth.size(); ++i)
      if (truth[i] >= 0) a.push_back(truth[i]), b.push_back(predicted[i]);
    result.labelled_anchors = static_cast<int>(a.size());
    if (!a.empty()) {
      result.purity = SuperGPurity(assignment, truth);
      result.instance_ari = AdjustedRandIndex(a, b);
    }
  }
  StageFolder out(run / "stage2");
  const float* background = d.background.data();
  const std::vector<int> instance_of_anchor = superg.InstanceOfAnchor(),
                         part_of_anchor = superg.PartOfAnchor();
  const std::vector<cv::Vec3f> by_superg = ColoursOf(superg.superg_of_anchor),
                               by_instance = ColoursOf(instance_of_anchor),
                               by_part = ColoursOf(part_of_anchor);
  for (int v : d.EvaluationViews()) {
    const View& view = d.views[v];
    const raster::RasterCamera camera = ToRasterCamera(view.camera, view.pose);
    WritePng(out.Preview(view),
             TileImages({view.rgb, RenderAnchorColours(stage1, camera, by_superg, background),
                         RenderAnchorColours(stage1, camera, by_instance, background),
                         RenderAnchorColours(stage1, camera, by_part, background)},
                        4));
  }
  const View& reference = d.views[d.train.front()];
  const std::vector<std::string> names = {"superg", "instance", "part"};
  const std::vector<std::vector<int>> labels = {superg.superg_of_anchor, instance_of_anchor,
                                                part_of_anchor};
  const raster::RasterCamera camera = ToRasterCamera(reference.camera, reference.pose);
  WriteGaussianPly(out.path() / "superg.ply",
                   NeuralGaussianCloud(stage1, camera, by_superg, names, labels));
  WriteGaussianPly(out.path() / "instances.ply",
                   NeuralGaussianCloud(stage1, camera, by_instance, names, labels));
  WriteGaussianPly(out.path() / "parts.ply",
                   NeuralGaussianCloud(stage1, camera, by_part, names, labels));

  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  Document summary("Stage 2");
  summary.Text("`" + result.clustering + "` clustering of " + std::to_string(result.anchors) +
               " anchors into " + std::to_string(result.superg) + " SuperGs (" +
               Fixed(result.clustering_seconds, 1) + " s), grouped into " +
               std::to_string(result.instances) + " instances and " + std::to_string(result.parts) +
               " parts (SuperG graph, k = " + std::to_string(grouping.graph_k) + ", " +
               grouping.linkage + " linkage, tau_Ins = " + Fixed(grouping.tau_ins, 1) +
               ", tau_Hier = " + Fixed(grouping.tau_hier, 1) + ").");
  summary.Table({"metric", "value"},
                {{"SuperG purity", Score(result.purity)},
                 {"instance ARI over anchors", Score(result.instance_ari)},
                 {"anchors with ground truth", std::to_string(result.labelled_anchors)}});
  summary.Text(
      "Previews: image, SuperGs, instances, parts (distinct colours). `superg.ply`, "
      "`instances.ply`, `parts.ply`: the neural Gaussians decoded at view " +
      reference.name +
      " as standard 3DGS PLYs coloured by SuperG, instance and part, with the three ids as extra "
      "properties.");
  AddPhaseTable(phases, steps, &summary);
  const nlohmann::json metrics{{"clustering", result.clustering},
                               {"anchors", result.anchors},
                               {"superg", result.superg},
                               {"instances", result.instances},
                               {"parts", result.parts},
                               {"clustering_seconds", result.clustering_seconds},
                               {"seconds", result.seconds},
                               {"purity", result.purity},
                               {"instance_ari", result.instance_ari},
                               {"labelled_anchors", result.labelled_anchors},
                               {"phase_ms_per_step", PhaseMetrics(phases, steps)},
                               {"peak_rss_mb", PeakResidentMb()}};
  out.Commit(metrics, summary, "summary.md", config);
  return result;
}

}  // namespace sg
