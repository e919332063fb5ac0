// LERF-OVS evaluation labels (LangSplat release): `frame_XXXXX.json` with info.{name,width,height}
// and objects[].{category, segmentation (one polygon of [x, y]), bbox}.
#pragma once

#include <filesystem>
#include <map>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

namespace sg {

struct LerfObject {
  std::string category;
  std::vector<cv::Point2d> polygon;
  int group = 0;
};

struct LerfFrameLabel {
  std::string image_name;  // info.name, e.g. "frame_00041.jpg"
  int width = 0, height = 0;
  std::vector<LerfObject> objects;

  // One CV_8U 0/1 mask per category: polygons filled, objects of the same category OR-ed.
  std::map<std::string, cv::Mat> CategoryMasks() const;
  std::vector<std::string> Categories() const;  // sorted, unique
};

LerfFrameLabel ReadLerfLabel(const std::filesystem::path& path);
void WriteLerfLabel(const std::filesystem::path& path, const LerfFrameLabel& label);

}  // namespace sg
