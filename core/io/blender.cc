#include "core/io/blender.h"

#include <tbb/parallel_for.h>

#include <Eigen/SVD>
#include <cmath>
#include <nlohmann/json.hpp>
#include <string>

#include "core/error.h"
#include "core/io/file.h"
#include "core/io/image.h"
#include "core/io/json_file.h"

namespace fs = std::filesystem;
using nlohmann::json;

namespace sg {
namespace {

constexpr double kPi = 3.14159265358979323846;

// Keys describing the camera may sit at the top level or, as instant-ngp and nerfstudio allow, be
// overridden per frame; the frame's value wins.
const json* FindKey(const json& frame, const json& top, const char* key) {
  if (frame.contains(key)) return &frame[key];
  if (top.contains(key)) return &top[key];
  return nullptr;
}

double Number(const json& value, const std::string& where, const std::string& what) {
  if (!value.is_number()) throw Error(where, what + " is not a number");
  const double v = value.get<double>();
  if (!std::isfinite(v)) throw Error(where, what + " is not finite");
  return v;
}

double PositiveNumber(const json& value, const std::string& where, const std::string& what) {
  const double v = Number(value, where, what);
  if (!(v > 0)) throw Error(where, what + " must be positive");
  return v;
}

int ImageSize(const json& value, const std::string& where, const std::string& what) {
  if (!value.is_number_integer() && !value.is_number_unsigned()) {
    // Some exporters write sizes as 800.0.
    const double v = Number(value, where, what);
    if (v != std::floor(v)) throw Error(where, what + " is not an integer");
  }
  const double v = value.get<double>();
  if (!(v >= 1 && v <= 1 << 20)) throw Error(where, what + " is not a plausible image size");
  return static_cast<int>(v);
}

// `file_path` relative to the json's folder, with ".png" appended when it has no extension (the
// NeRF synthetic scenes store "./train/r_0").
fs::path ImagePath(const fs::path& folder, const std::string& file_path) {
  fs::path p = (folder / file_path).lexically_normal();
  if (!p.has_extension()) p += ".png";
  return p;
}

// Blender's camera-to-world matrix (OpenGL axes: x right, y up, z backward) as a world-to-camera
// pose in OpenCV axes (x right, y down, z forward).
Pose PoseFromTransform(const json& m, const std::string& where, const std::string& frame) {
  const std::string what = frame + ": transform_matrix";
  if (!m.is_array() || (m.size() != 4 && m.size() != 3))
    throw Error(where, what + " must be a 4x4 (or 3x4) array of numbers");
  Eigen::Matrix4d c2w = Eigen::Matrix4d::Identity();
  for (size_t r = 0; r < m.size(); ++r) {
    if (!m[r].is_array() || m[r].size() != 4)
      throw Error(where, what + " must be a 4x4 (or 3x4) array of numbers");
    for (size_t c = 0; c < 4; ++c) {
      if (!m[r][c].is_number()) throw Error(where, what + " has a non-numeric entry");
      c2w(static_cast<int>(r), static_cast<int>(c)) = m[r][c].get<double>();
    }
  }
  if (!c2w.allFinite()) throw Error(where, what + " has a non-finite entry");
  if ((c2w.row(3) - Eigen::RowVector4d(0, 0, 0, 1)).cwiseAbs().maxCoeff() > 1e-6)
    throw Error(where, what + " has a last row other than (0, 0, 0, 1)");
  const Eigen::Matrix3d r_gl = c2w.topLeftCorner<3, 3>();
  // Stored in float precision, so the rotation is orthonormal only to about 1e-6; larger errors
  // mean a scaled, sheared or mirrored matrix, which no pose can represent.
  if ((r_gl.transpose() * r_gl - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() > 1e-3 ||
      r_gl.determinant() < 0)
    throw Error(where, what + " is not a rigid transform (its rotation part is not a rotation)");
  const Eigen::Matrix3d r_cv = r_gl * Eigen::Vector3d(1, -1, -1).asDiagonal();
  // Snap to the nearest rotation so R^T is exactly the inverse used by Pose.
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(r_cv, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::Matrix3d r_c2w = svd.matrixU() * svd.matrixV().transpose();
  Pose pose;
  pose.R = r_c2w.transpose();
  pose.t = -pose.R * c2w.topRightCorner<3, 1>();
  return pose;
}

// Refuses lens distortion rather than silently treating a distorted camera as a pinhole.
void CheckNoDistortion(const json& frame, const json& top, const std::string& where,
                       const std::string& what) {
  for (const char* key : {"k1", "k2", "k3", "k4", "p1", "p2"}) {
    const json* v = FindKey(frame, top, key);
    if (v && Number(*v, where, what + key) != 0)
      throw Error(where, what + key +
                             " is non-zero: distorted cameras are unsupported; undistort "
                             "the images first");
  }
}

struct FrameInfo {
  std::string label;  // "frame 3" for messages
  fs::path image_path;
  Pose pose;
};

}  // namespace

std::vector<View> ReadBlenderTransforms(const fs::path& json_path, const BlenderOptions& options) {
  const std::string where = json_path.string();
  const json top = ReadJsonFile(json_path);
  if (!top.is_object()) throw Error(where, "expected a JSON object at the top level");
  if (!top.contains("frames")) throw Error(where, "missing key 'frames'");
  const json& frames = top["frames"];
  if (!frames.is_array()) throw Error(where, "'frames' is not an array");
  if (frames.empty()) throw Error(where, "'frames' is empty");

  const fs::path folder = json_path.parent_path();
  std::vector<FrameInfo> infos(frames.size());
  for (size_t i = 0; i < frames.size(); ++i) {
    const json& frame = frames[i];
    FrameInfo& info = infos[i];
    info.label = "frame " + std::to_string(i);
    if (!frame.is_object()) throw Error(where, info.label + " is not an object");
    if (!frame.contains("file_path")) throw Error(where, info.label + ": missing key 'file_path'");
    if (!frame["file_path"].is_string() || frame["file_path"].get<std::string>().empty())
      throw Error(where, info.label + ": 'file_path' is not a non-empty string");
    if (!frame.contains("transform_matrix"))
      throw Error(where, info.label + ": missing key 'transform_matrix'");
    info.image_path = ImagePath(folder, frame["file_path"].get<std::string>());
    info.pose = PoseFromTransform(frame["transform_matrix"], where, info.label);
    CheckNoDistortion(frame, top, where, info.label + ": ");
    // Checked up front so a missing image is reported the same way with or without loading.
    std::error_code ec;
    if (!fs::is_regular_file(info.image_path, ec))
      throw Error(info.image_path, "image of " + info.label + " in " + where + " not found");
  }

  std::vector<View> views(frames.size());
  if (options.load_images) {
    tbb::parallel_for(size_t{0}, views.size(), [&](size_t i) {
      RgbImage image = ReadRgbImage(infos[i].image_path, options.background);
      views[i].rgb = std::move(image.rgb);
      views[i].alpha = std::move(image.alpha);
    });
  }

  // Image size: the file's w/h, else the first image's size; every frame must have the same.
  int width = 0, height = 0;
  {
    const json* w = FindKey(frames[0], top, "w");
    const json* h = FindKey(frames[0], top, "h");
    if (w && h) {
      width = ImageSize(*w, where, infos[0].label + ": w");
      height = ImageSize(*h, where, infos[0].label + ": h");
    } else if (options.load_images) {
      width = views[0].rgb.cols;
      height = views[0].rgb.rows;
    } else {
      const RgbImage first = ReadRgbImage(infos[0].image_path, options.background);
      width = first.rgb.cols;
      height = first.rgb.rows;
    }
  }
  const std::string size = std::to_string(width) + "x" + std::to_string(height);

  for (size_t i = 0; i < frames.size(); ++i) {
    const json& frame = frames[i];
    const std::string what = infos[i].label + ": ";
    View& view = views[i];
    view.name = infos[i].image_path.stem().string();
    view.image_path = infos[i].image_path;
    view.pose = infos[i].pose;

    Camera& cam = view.camera;
    const json* w = FindKey(frame, top, "w");
    const json* h = FindKey(frame, top, "h");
    cam.width = w ? ImageSize(*w, where, what + "w") : width;
    cam.height = h ? ImageSize(*h, where, what + "h") : height;
    if (cam.width != width || cam.height != height)
      throw Error(where, what + "w/h give " + std::to_string(cam.width) + "x" +
                             std::to_string(cam.height) + ", but the first frame is " + size +
                             "; all images of one transforms file must have the same size");
    if (options.load_images && (view.rgb.cols != width || view.rgb.rows != height))
      throw Error(view.image_path, "image of " + infos[i].label + " in " + where + " is " +
                                       std::to_string(view.rgb.cols) + "x" +
                                       std::to_string(view.rgb.rows) + ", expected " + size +
                                       "; all images of one transforms file must have the same "
                                       "size");

    // Focal lengths in pixels: fl_x/fl_y when given, else from the fields of view.
    if (const json* fl_x = FindKey(frame, top, "fl_x")) {
      cam.fx = PositiveNumber(*fl_x, where, what + "fl_x");
    } else if (const json* angle_x = FindKey(frame, top, "camera_angle_x")) {
      const double a = PositiveNumber(*angle_x, where, what + "camera_angle_x");
      if (a >= kPi) throw Error(where, what + "camera_angle_x must be below pi");
      cam.fx = 0.5 * cam.width / std::tan(0.5 * a);
    } else {
      throw Error(where, what + "missing key 'camera_angle_x' (or 'fl_x')");
    }
    if (const json* fl_y = FindKey(frame, top, "fl_y")) {
      cam.fy = PositiveNumber(*fl_y, where, what + "fl_y");
    } else if (const json* angle_y = FindKey(frame, top, "camera_angle_y")) {
      const double a = PositiveNumber(*angle_y, where, what + "camera_angle_y");
      if (a >= kPi) throw Error(where, what + "camera_angle_y must be below pi");
      cam.fy = 0.5 * cam.height / std::tan(0.5 * a);
    } else {
      cam.fy = cam.fx;
    }
    const json* cx = FindKey(frame, top, "cx");
    const json* cy = FindKey(frame, top, "cy");
    cam.cx = cx ? Number(*cx, where, what + "cx") : 0.5 * cam.width;
    cam.cy = cy ? Number(*cy, where, what + "cy") : 0.5 * cam.height;
  }
  return views;
}

}  // namespace sg
