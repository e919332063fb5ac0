#include "core/scannet_dataset.h"

#include <algorithm>
#include <cmath>
#include <iostream>
#include <mutex>
#include <opencv2/imgproc.hpp>
#include <sstream>
#include <utility>
#include <vector>

#include "core/error.h"
#include "core/io/image.h"

namespace fs = std::filesystem;

namespace sg {
namespace {

constexpr const char* kLabelTsv = "scannetv2-labels.combined.tsv";
// Bad poses named one by one before the rest are only counted (a scan can have hundreds).
constexpr int kNamedSkips = 5;

fs::path Under(const fs::path& root, const fs::path& p) { return p.is_absolute() ? p : root / p; }

// The frames of color/ by index: reader.py writes <index>.jpg.
std::vector<std::pair<int, fs::path>> ColorFrames(const fs::path& dir) {
  std::vector<std::pair<int, fs::path>> frames;
  for (const auto& entry : fs::directory_iterator(dir)) {
    const std::string ext = entry.path().extension().string();
    if (ext != ".jpg" && ext != ".jpeg" && ext != ".png") continue;
    const std::string stem = entry.path().stem().string();
    if (stem.empty() || stem.size() > 9 ||
        stem.find_first_not_of("0123456789") != std::string::npos)
      throw Error(entry.path(), "frame name is not an integer index (reader.py writes <i>.jpg)");
    frames.emplace_back(std::stoi(stem), entry.path());
  }
  std::sort(frames.begin(), frames.end());
  for (size_t i = 1; i < frames.size(); ++i)
    if (frames[i].first == frames[i - 1].first)
      throw Error(frames[i].second, "frame " + std::to_string(frames[i].first) +
                                        " appears twice in color/ (" +
                                        frames[i - 1].second.filename().string() + ")");
  return frames;
}

// World-to-camera from ScanNet's camera-to-world, both in OpenCV axes; a matrix that is not a
// rigid transform is an error (a finite pose ScanNet writes always is one).
Pose PoseFromCameraToWorld(const Eigen::Matrix4d& m, const fs::path& path) {
  const Eigen::Matrix3d R = m.topLeftCorner<3, 3>();
  const double orthogonality =
      (R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
  if (orthogonality > 1e-3 || std::abs(R.determinant() - 1) > 1e-3 ||
      m.row(3).cwiseAbs().head<3>().maxCoeff() > 1e-9 || std::abs(m(3, 3) - 1) > 1e-9)
    throw Error(path,
                "not a rigid camera-to-world transform (rotation block not orthonormal or "
                "last row not 0 0 0 1)");
  Pose pose;
  pose.R = R.transpose();
  pose.t = -pose.R * m.topRightCorner<3, 1>();
  return pose;
}

// <scene>_vh_clean_2.ply named after the folder, else the one such file in it.
fs::path FindMesh(const fs::path& root) {
  fs::path scene = root.lexically_normal();
  if (scene.filename().empty()) scene = scene.parent_path();
  const fs::path named = root / (scene.filename().string() + "_vh_clean_2.ply");
  if (fs::exists(named)) return named;
  std::vector<fs::path> found;
  for (const auto& entry : fs::directory_iterator(root)) {
    const std::string name = entry.path().filename().string();
    const std::string suffix = "_vh_clean_2.ply";
    if (name.size() > suffix.size() &&
        name.compare(name.size() - suffix.size(), suffix.size(), suffix) == 0)
      found.push_back(entry.path());
  }
  if (found.size() > 1)
    throw Error(root, "holds " + std::to_string(found.size()) +
                          " *_vh_clean_2.ply meshes; keep the scene's own");
  return found.empty() ? fs::path() : found[0];
}

fs::path FindLabelTsv(const fs::path& root, const DatasetOptions& options) {
  if (!options.scannet_labels_tsv.empty()) {
    const fs::path given = Under(root, options.scannet_labels_tsv);
    if (!fs::exists(given)) throw Error(given, "label map (scene.scannet_labels_tsv) not found");
    return given;
  }
  // ScanNet ships the tsv once, beside the scans.
  fs::path scene = root.lexically_normal();
  if (scene.filename().empty()) scene = scene.parent_path();
  for (const fs::path& p : {root / kLabelTsv, scene.parent_path() / kLabelTsv})
    if (fs::exists(p)) return p;
  throw Error(root / kLabelTsv,
              "missing: label-filt/ holds raw ScanNet ids, which this file (from the ScanNet "
              "release, or set scene.scannet_labels_tsv) maps to NYU40 classes");
}

std::mutex unmapped_mutex;

}  // namespace

bool IsScanNetExport(const fs::path& root) {
  return fs::is_directory(root / "color") && fs::is_directory(root / "pose") &&
         fs::is_directory(root / "intrinsic");
}

void LoadScanNetFrames(const fs::path& root, const DatasetOptions& options, Dataset* d) {
  if (options.scannet_train_every < 1) throw Error("scene.scannet_train_every", "must be >= 1");
  if (options.scannet_test_every < 1) throw Error("scene.scannet_test_every", "must be >= 1");
  for (const char* folder : {"color", "pose", "intrinsic"})
    if (!fs::is_directory(root / folder))
      throw Error(root / folder,
                  "folder not found (ScanNet's exported frames need color/, pose/ "
                  "and intrinsic/)");
  const fs::path intrinsic_file = root / "intrinsic" / "intrinsic_color.txt";
  if (!fs::exists(intrinsic_file))
    throw Error(intrinsic_file,
                "missing: the colour camera's intrinsics (reader.py "
                "--export_intrinsics writes it)");
  const ScanNetIntrinsics k = ReadScanNetIntrinsics(intrinsic_file);

  const std::vector<std::pair<int, fs::path>> frames = ColorFrames(root / "color");
  int skipped = 0, width = 0, height = 0, test_candidates = 0;
  for (const auto& [index, image_path] : frames) {
    const fs::path pose_file = root / "pose" / (std::to_string(index) + ".txt");
    if (!fs::exists(pose_file))
      throw Error(pose_file, "missing: the pose of " + image_path.filename().string());
    const Eigen::Matrix4d camera_to_world = ReadScanNetMatrix(pose_file);
    if (!IsFinitePose(camera_to_world)) {
      if (skipped++ < kNamedSkips)
        std::cerr << "scene: skipping frame " << index << ": " << pose_file.string()
                  << " is not finite (ScanNet's mark of lost tracking)\n";
      continue;
    }
    // A test frame that scene.scannet_test_every leaves out is not read at all.
    const bool train = index % options.scannet_train_every == 0;
    if (!train && test_candidates++ % options.scannet_test_every != 0) continue;
    View view;
    view.name = std::to_string(index);
    view.image_path = image_path;
    view.pose = PoseFromCameraToWorld(camera_to_world, pose_file);
    // Every frame of a scan has the colour camera's size; read it from the first one when images
    // are not loaded.
    if (options.load_images || width == 0) {
      const RgbImage rgb = ReadRgbImage(image_path, options.background);
      if (width == 0) {
        width = rgb.rgb.cols;
        height = rgb.rgb.rows;
      } else if (rgb.rgb.cols != width || rgb.rgb.rows != height) {
        throw Error(image_path, "image is " + std::to_string(rgb.rgb.cols) + "x" +
                                    std::to_string(rgb.rgb.rows) + ", the scan's first frame " +
                                    std::to_string(width) + "x" + std::to_string(height));
      }
      if (options.load_images) view.rgb = rgb.rgb;
    }
    // ScanNet's principal point counts pixel centres from 0, ours from 0.5 (core/camera.h).
    view.camera.width = width;
    view.camera.height = height;
    view.camera.fx = k.fx;
    view.camera.fy = k.fy;
    view.camera.cx = k.cx + 0.5;
    view.camera.cy = k.cy + 0.5;
    view.Downscale(options.image_downscale);
    (train ? d->train : d->test).push_back(static_cast<int>(d->views.size()));
    d->views.push_back(std::move(view));
  }
  if (skipped > kNamedSkips)
    std::cerr << "scene: skipped " << skipped << " frames with non-finite poses in all\n";
  const std::string n = std::to_string(options.scannet_train_every);
  d->split =
      "frames with index % " + n + " == 0 train (SuperGSeg's ScanNet split), " +
      (options.scannet_test_every > 1 ? "every " + std::to_string(options.scannet_test_every) +
                                            "-th of the frames in between is test"
                                      : "the frames in between are test");
  if (skipped > 0)
    d->split += "; " + std::to_string(skipped) + (skipped == 1 ? " frame" : " frames") +
                " without a pose skipped";

  ScanNetParts parts;
  if (fs::is_directory(root / "depth")) parts.depth_dir = root / "depth";
  parts.mesh = FindMesh(root);
  if (!parts.mesh.empty()) {
    const fs::path labels = fs::path(parts.mesh).replace_extension(".labels.ply");
    if (fs::exists(labels)) parts.mesh_labels = labels;
    const ScanNetMesh mesh = ReadScanNetMesh(parts.mesh);
    d->seed_points = mesh.points;
    d->seed_colors = mesh.colors;
  }
  if (fs::is_directory(root / "label-filt")) {
    parts.label_dir = root / "label-filt";
    parts.nyu40_of_raw = ReadScanNetLabelTsv(FindLabelTsv(root, options));
    ClassMap map;
    map.classes.assign(ScanNetClassNames().begin(), ScanNetClassNames().end());
    map.ignore_label = 255;
    d->class_map = map;
    d->semantic_dir = parts.label_dir;
  }
  d->scannet = std::move(parts);
}

cv::Mat ScanNetSemanticFor(const Dataset& d, int view) {
  const ScanNetParts& parts = *d.scannet;
  if (parts.label_dir.empty())
    throw Error(d.root / "label-filt",
                "folder not found: the scene has no semantic labels "
                "(unpack <scene>_2d-label-filt.zip into the scene)");
  const View& v = d.views.at(view);
  const fs::path path = parts.label_dir / (v.name + ".png");
  const cv::Mat raw = ReadLabelImage(path);
  UnmappedLabels unmapped;
  cv::Mat labels = MapScanNetLabels(raw, parts.nyu40_of_raw, d.class_map->ignore_label, &unmapped);
  if (!unmapped.ids.empty()) {
    const std::lock_guard<std::mutex> lock(unmapped_mutex);
    if (parts.unmapped->ids.empty())
      std::cerr << "scene: " << path.string() << " has raw label id " << *unmapped.ids.begin()
                << ", which the label tsv lacks: such pixels are ignored (said once; the "
                   "evaluation counts them)\n";
    parts.unmapped->ids.insert(unmapped.ids.begin(), unmapped.ids.end());
    parts.unmapped->pixels += unmapped.pixels;
  }
  const int W = v.camera.width, H = v.camera.height;
  if (labels.cols != W || labels.rows != H) {
    // Another size of the same frame (the colour frame's full size before scene.image_downscale,
    // or an export at another resolution) scales; another aspect ratio is another camera.
    if (std::abs(double(labels.cols) * H - double(W) * labels.rows) >
        0.02 * double(W) * labels.rows)
      throw Error(path, "label image is " + std::to_string(labels.cols) + "x" +
                            std::to_string(labels.rows) + ", not the shape of the " +
                            std::to_string(W) + "x" + std::to_string(H) + " colour view");
    cv::resize(labels, labels, cv::Size(W, H), 0, 0, cv::INTER_NEAREST);
  }
  return labels;
}

std::string DescribeScanNetParts(const ScanNetParts& parts) {
  std::ostringstream s;
  s << "  ScanNet: label-filt "
    << (parts.label_dir.empty() ? "none"
                                : std::to_string(parts.nyu40_of_raw.size()) + " raw ids in the tsv")
    << ", depth " << (parts.depth_dir.empty() ? "none" : "yes") << ", mesh "
    << (parts.mesh.empty() ? "none" : parts.mesh.filename().string())
    << (parts.mesh_labels.empty() ? "" : " with vertex labels") << "\n";
  return s.str();
}

}  // namespace sg
