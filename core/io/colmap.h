// COLMAP sparse models, text and binary (cameras, images, points3D), as COLMAP writes them.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <cstdint>
#include <filesystem>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "core/camera.h"

namespace sg {

struct ColmapCamera {
  int id = 0;
  std::string model;  // "PINHOLE", "SIMPLE_PINHOLE", "OPENCV", ...
  int width = 0, height = 0;
  std::vector<double> params;
};

struct ColmapImage {
  int id = 0;
  Eigen::Quaterniond q{1, 0, 0, 0};  // world to camera, stored (w, x, y, z)
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
  int camera_id = 0;
  std::string name;  // path relative to the images folder
  std::vector<Eigen::Vector2d> points2d;
  std::vector<int64_t> point3d_ids;  // -1 where the observation has no 3D point
};

struct ColmapPoint3D {
  int64_t id = 0;
  Eigen::Vector3d xyz = Eigen::Vector3d::Zero();
  std::array<uint8_t, 3> rgb{0, 0, 0};
  double error = 0;
  std::vector<std::pair<int, int>> track;  // (image id, point2D index)
};

struct ColmapModel {
  std::map<int, ColmapCamera> cameras;
  std::map<int, ColmapImage> images;
  std::map<int64_t, ColmapPoint3D> points;
};

// Reads `dir`/{cameras,images,points3D}.bin if present, else the .txt files. Cross-references
// (camera ids of images, image ids and point2D indices of tracks) are checked.
ColmapModel ReadColmapModel(const std::filesystem::path& dir);
ColmapModel ReadColmapText(const std::filesystem::path& dir);
ColmapModel ReadColmapBinary(const std::filesystem::path& dir);
void WriteColmapText(const ColmapModel& model, const std::filesystem::path& dir);
void WriteColmapBinary(const ColmapModel& model, const std::filesystem::path& dir);

// PINHOLE and SIMPLE_PINHOLE only; other models are refused with a message to undistort first.
// `where` names the file for the error message.
Camera ToPinholeCamera(const ColmapCamera& camera, const std::string& where);

}  // namespace sg
