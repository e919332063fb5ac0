#include "core/synthetic/scannet_writer.h"

#include <limits>
#include <random>
#include <vector>

#include "core/io/file.h"
#include "core/io/image.h"
#include "core/io/langsplat.h"
#include "core/io/scannet.h"
#include "core/io/text_features.h"
#include "core/synthetic/clip_vocabulary.h"
#include "core/synthetic/ray_caster.h"
#include "core/synthetic/sam_simulator.h"
#include "core/synthetic/scene_files.h"

namespace fs = std::filesystem;

namespace sg::synthetic {
namespace {

// The paper's split, which the frame numbers are chosen to reproduce (scene.scannet_train_every).
constexpr int kTrainEvery = 20;
constexpr int kLostTrackingFrame = 1;
constexpr int kOtherFurniture = 39;  // NYU40 id

// The NYU40 id of each class of the class map: its ScanNet class by name, else otherfurniture.
std::vector<int> Nyu40OfClasses(const ClassMap& classes) {
  std::vector<int> nyu40;
  for (const std::string& name : classes.classes) {
    int id = kOtherFurniture;
    for (int c = 0; c < kScanNetClasses; ++c)
      if (ScanNetClassNames()[c] == name) id = ScanNetNyu40Ids()[c];
    nyu40.push_back(id);
  }
  return nyu40;
}

// The vocabulary and the 20 ScanNet class names. The compiled-in vocabulary has CLIP embeddings
// for few of them (wall, floor, table, chair), so the others get stand-ins: otherfurniture, onto
// which most synthetic categories map, the normalised mean of their embeddings; the rest random
// unit vectors orthogonal to the modality gap, which no synthetic feature is near. A real scene's
// come from experiments/scripts/encode_text.py.
TextFeatures ScanNetTextFeatures(const TextFeatures& vocabulary, const ClassMap& classes,
                                 const std::vector<int>& nyu40, const Eigen::VectorXf& gap,
                                 uint64_t seed) {
  std::vector<std::string> names = vocabulary.names;
  std::vector<Eigen::VectorXf> rows;
  for (Eigen::Index r = 0; r < vocabulary.embeddings.rows(); ++r)
    rows.emplace_back(vocabulary.embeddings.row(r).transpose());
  const Eigen::Index D = vocabulary.embeddings.cols();
  std::mt19937_64 rng(seed ^ 0x5ca77e7ULL);
  std::normal_distribution<float> normal;
  for (const std::string& name : ScanNetClassNames()) {
    if (vocabulary.Find(name) >= 0) continue;
    Eigen::VectorXf e = Eigen::VectorXf::Zero(D);
    if (name == "otherfurniture") {
      for (size_t c = 0; c < classes.classes.size(); ++c)
        if (nyu40[c] == kOtherFurniture)
          e += vocabulary.embeddings.row(vocabulary.Require(classes.classes[c], "vocabulary"))
                   .transpose();
    }
    if (e.squaredNorm() == 0) {
      for (Eigen::Index k = 0; k < D; ++k) e[k] = normal(rng);
      e -= e.dot(gap) * gap;
    }
    names.push_back(name);
    rows.push_back(e.normalized());
  }
  TextFeatures out;
  out.names = names;
  out.embeddings.resize(static_cast<Eigen::Index>(rows.size()), D);
  for (size_t r = 0; r < rows.size(); ++r)
    out.embeddings.row(static_cast<Eigen::Index>(r)) = rows[r].transpose();
  return out;
}

// ScanNet's camera-to-world, from our world-to-camera (both OpenCV axes).
Eigen::Matrix4d CameraToWorld(const Pose& pose) {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.topLeftCorner<3, 3>() = pose.R.transpose();
  m.topRightCorner<3, 1>() = pose.Center();
  return m;
}

}  // namespace

SynthSummary WriteScanNetScene(const fs::path& dir, const std::string& scene_name,
                               const SceneLayout& layout, const Preset& preset,
                               const SynthOptions& options) {
  const TextFeatures& vocabulary = ClipVocabulary();
  const Eigen::VectorXf gap = ModalityGapDirection(vocabulary, options.seed);
  const ClassMap classes = MakeClassMap(layout);
  const std::vector<int> nyu40 = Nyu40OfClasses(classes);
  // Raw ids: class c is raw id c + 1 (0 is ScanNet's "unannotated").
  std::vector<ScanNetLabelRow> rows;
  for (size_t c = 0; c < classes.classes.size(); ++c) {
    const int s = ScanNetClassOfNyu40(nyu40[c]);
    rows.push_back({static_cast<int>(c) + 1, classes.classes[c], nyu40[c], ScanNetClassNames()[s]});
  }
  WriteScanNetLabelTsv(dir / "scannetv2-labels.combined.tsv", rows);

  SynthSummary summary;
  summary.width = preset.width;
  summary.height = preset.height;
  for (const SceneObject& o : layout.objects) (o.stuff ? summary.stuff : summary.objects)++;
  summary.parts = static_cast<int>(layout.parts.size());

  // Frame numbers: training view k is 20k, test view j goes between training views, after a slot.
  int train_count = 0, test_count = 0;
  for (const CameraView& v : layout.views) (v.test ? test_count : train_count)++;
  std::vector<int> frame(layout.views.size());
  {
    int t = 0, q = 0;
    std::vector<int> used(static_cast<size_t>(train_count) + 1, 0);
    for (size_t v = 0; v < layout.views.size(); ++v) {
      if (!layout.views[v].test) {
        frame[v] = kTrainEvery * t++;
      } else {
        const int slot = test_count > 0 ? q++ * train_count / test_count : 0;
        frame[v] = kTrainEvery * slot + kTrainEvery / 2 + used[slot]++;
      }
    }
  }

  const Camera& c = layout.views.front().camera;
  Eigen::Matrix4d intrinsics = Eigen::Matrix4d::Identity();
  intrinsics(0, 0) = c.fx;
  intrinsics(1, 1) = c.fy;
  // ScanNet counts pixel centres from 0, the scene's camera from 0.5.
  intrinsics(0, 2) = c.cx - 0.5;
  intrinsics(1, 2) = c.cy - 0.5;
  for (const char* name : {"intrinsic_color.txt", "intrinsic_depth.txt"})
    WriteScanNetMatrix(dir / "intrinsic" / name, intrinsics);
  for (const char* name : {"extrinsic_color.txt", "extrinsic_depth.txt"})
    WriteScanNetMatrix(dir / "intrinsic" / name, Eigen::Matrix4d::Identity());

  ScanNetMesh mesh;
  std::mt19937_64 rng(options.seed ^ 0x3e5a1cULL);
  const int per_view = std::max(1, preset.seed_points / static_cast<int>(layout.views.size()));
  int train_seen = 0;
  for (size_t v = 0; v < layout.views.size(); ++v) {
    const CameraView& view = layout.views[v];
    const RenderedView r = RenderView(layout, view, preset.supersampling);
    const int H = preset.height, W = preset.width;
    cv::Mat raw(H, W, CV_16U, cv::Scalar(0));
    for (int k = 0; k < H * W; ++k) {
      const int o = r.object_ids.ptr<int>()[k];
      if (o >= 0)
        raw.ptr<uint16_t>()[k] =
            static_cast<uint16_t>(classes.Find(layout.objects[o].category) + 1);
    }
    std::vector<int> written = {frame[v]};
    if (frame[v] == 0) written.push_back(kLostTrackingFrame);
    for (int f : written) {
      const std::string name = std::to_string(f);
      WriteImage(dir / "color" / (name + ".jpg"), r.rgb);
      WriteScanNetDepth(dir / "depth" / (name + ".png"), r.depth);
      WritePng(dir / "label-filt" / (name + ".png"), raw);
      Eigen::Matrix4d pose = CameraToWorld(view.pose);
      if (f == kLostTrackingFrame) pose.setConstant(-std::numeric_limits<double>::infinity());
      WriteScanNetMatrix(dir / "pose" / (name + ".txt"), pose);
    }
    const std::string name = std::to_string(frame[v]);
    const LanguageMasks masks =
        SimulateSam(layout, r, vocabulary, gap, options.faults, options.seed * 7919 + v);
    WriteLangSplatFeatures(dir / "language_features", name, masks);
    summary.masks += static_cast<int>(masks.features.rows());
    if (view.test || train_seen++ % preset.ground_truth_every == 0)
      WriteGroundTruth(dir / "gt", name, layout, r);
    // Mesh vertices: surface points hit by this view's pixel centres.
    for (int n = 0, attempt = 0; n < per_view && attempt < 20 * per_view; ++attempt) {
      const int x = std::uniform_int_distribution<int>(0, W - 1)(rng);
      const int y = std::uniform_int_distribution<int>(0, H - 1)(rng);
      const int o = r.object_ids.at<int>(y, x);
      if (o < 0 || r.depth.at<float>(y, x) <= 0) continue;
      const cv::Vec3f p = r.points.at<cv::Vec3f>(y, x), rgb = r.rgb.at<cv::Vec3f>(y, x);
      mesh.points.emplace_back(p[0], p[1], p[2]);
      mesh.colors.emplace_back(rgb[0], rgb[1], rgb[2]);
      mesh.labels.push_back(nyu40[classes.Find(layout.objects[o].category)]);
      ++n;
    }
    (view.test ? summary.test_views : summary.train_views)++;
    if (options.progress)
      options.progress(static_cast<int>(v) + 1, static_cast<int>(layout.views.size()));
  }
  summary.points = static_cast<int>(mesh.points.size());
  WriteScanNetMesh(dir / (scene_name + "_vh_clean_2.labels.ply"), mesh);
  mesh.labels.clear();
  WriteScanNetMesh(dir / (scene_name + "_vh_clean_2.ply"), mesh);
  WriteTextFeaturesJson(dir / "text_features.json",
                        ScanNetTextFeatures(vocabulary, classes, nyu40, gap, options.seed));
  WriteFileAtomic(dir / "scene.json",
                  SceneJson(layout, options, preset, "ScanNet export").dump(2) + "\n");
  return summary;
}

}  // namespace sg::synthetic
