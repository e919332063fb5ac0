#include "core/io/lerf_labels.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>
#include <set>
#include <string>
#include <vector>

#include "core/error.h"
#include "core/io/file.h"
#include "core/io/json_file.h"

namespace fs = std::filesystem;
using nlohmann::json;
using nlohmann::ordered_json;

namespace sg {
namespace {

// Larger images are taken as a corrupt header rather than a real frame.
constexpr int kMaxImageSide = 100000;
// Vertices may lie outside the image (fillPoly clips), but not absurdly far: this keeps the
// rounded pixel coordinates well inside int.
constexpr double kMaxCoordinate = 1e6;

std::string ObjectWhere(const std::string& where, size_t index) {
  return where + ": objects[" + std::to_string(index) + "]";
}

// The checks shared by the reader, the writer and CategoryMasks.
void Validate(const LerfFrameLabel& label, const std::string& where) {
  if (label.width <= 0 || label.height <= 0 || label.width > kMaxImageSide ||
      label.height > kMaxImageSide)
    throw Error(where, "image size " + std::to_string(label.width) + "x" +
                           std::to_string(label.height) + " is not in [1, " +
                           std::to_string(kMaxImageSide) + "]");
  for (size_t i = 0; i < label.objects.size(); ++i) {
    const LerfObject& object = label.objects[i];
    if (object.category.empty()) throw Error(ObjectWhere(where, i), "empty category");
    if (object.polygon.size() < 3)
      throw Error(ObjectWhere(where, i), "polygon of '" + object.category + "' has " +
                                             std::to_string(object.polygon.size()) +
                                             " points, needs at least 3");
    for (size_t k = 0; k < object.polygon.size(); ++k) {
      const cv::Point2d& p = object.polygon[k];
      if (!std::isfinite(p.x) || !std::isfinite(p.y))
        throw Error(ObjectWhere(where, i), "point " + std::to_string(k) + " is not finite");
      if (std::abs(p.x) > kMaxCoordinate || std::abs(p.y) > kMaxCoordinate)
        throw Error(ObjectWhere(where, i),
                    "point " + std::to_string(k) + " lies absurdly far outside the image");
    }
  }
}

// Reads a required integer member of `object`.
int RequireInt(const json& object, const char* key, const std::string& where) {
  const auto it = object.find(key);
  if (it == object.end()) throw Error(where, std::string("missing key '") + key + "'");
  if (!it->is_number_integer())
    throw Error(where, std::string("'") + key + "' must be an integer, found " + it->dump());
  const bool in_range =
      it->is_number_unsigned()
          ? it->get<uint64_t>() <= static_cast<uint64_t>(std::numeric_limits<int>::max())
          : it->get<int64_t>() >= std::numeric_limits<int>::min() &&
                it->get<int64_t>() <= std::numeric_limits<int>::max();
  if (!in_range)
    throw Error(where, std::string("'") + key + "' = " + it->dump() + " is out of range");
  return it->get<int>();
}

const json& RequireMember(const json& object, const char* key, const std::string& where) {
  const auto it = object.find(key);
  if (it == object.end()) throw Error(where, std::string("missing key '") + key + "'");
  return *it;
}

LerfObject ParseObject(const json& value, const std::string& where) {
  if (!value.is_object()) throw Error(where, "expected an object");
  LerfObject object;
  const json& category = RequireMember(value, "category", where);
  if (!category.is_string()) throw Error(where, "'category' must be a string");
  object.category = category.get<std::string>();
  // labelme leaves the group null when none was set.
  const auto group = value.find("group");
  if (group != value.end() && !group->is_null()) object.group = RequireInt(value, "group", where);
  const json& segmentation = RequireMember(value, "segmentation", where);
  if (!segmentation.is_array())
    throw Error(where, "'segmentation' must be an array of [x, y] points");
  for (size_t k = 0; k < segmentation.size(); ++k) {
    const json& point = segmentation[k];
    if (!point.is_array() || point.size() != 2 || !point[0].is_number() || !point[1].is_number())
      throw Error(where,
                  "segmentation[" + std::to_string(k) + "] must be [x, y], found " + point.dump());
    object.polygon.emplace_back(point[0].get<double>(), point[1].get<double>());
  }
  return object;
}

// Vertices in integer pixels, rounded to the nearest one (half up).
std::vector<cv::Point> PixelPolygon(const std::vector<cv::Point2d>& polygon) {
  std::vector<cv::Point> out;
  out.reserve(polygon.size());
  for (const cv::Point2d& p : polygon)
    out.emplace_back(static_cast<int>(std::floor(p.x + 0.5)),
                     static_cast<int>(std::floor(p.y + 0.5)));
  return out;
}

double ShoelaceArea(const std::vector<cv::Point2d>& polygon) {
  double twice = 0.0;
  for (size_t i = 0, n = polygon.size(); i < n; ++i) {
    const cv::Point2d& a = polygon[i];
    const cv::Point2d& b = polygon[(i + 1) % n];
    twice += a.x * b.y - b.x * a.y;
  }
  return std::abs(twice) / 2.0;
}

}  // namespace

std::map<std::string, cv::Mat> LerfFrameLabel::CategoryMasks() const {
  Validate(*this, "LERF label " + image_name);
  std::map<std::string, cv::Mat> masks;
  for (const LerfObject& object : objects) {
    cv::Mat& mask = masks[object.category];
    if (mask.empty()) mask = cv::Mat::zeros(height, width, CV_8U);
    // fillPoly's convention: vertices on integer pixels, the boundary pixels included, so a mask
    // covers about half a perimeter more pixels than the polygon's geometric area.
    const std::vector<std::vector<cv::Point>> polygons = {PixelPolygon(object.polygon)};
    cv::fillPoly(mask, polygons, cv::Scalar(1), cv::LINE_8);
  }
  return masks;
}

std::vector<std::string> LerfFrameLabel::Categories() const {
  std::set<std::string> unique;
  for (const LerfObject& object : objects) unique.insert(object.category);
  return {unique.begin(), unique.end()};
}

LerfFrameLabel ReadLerfLabel(const fs::path& path) {
  const std::string where = path.string();
  const json root = ReadJsonFile(path);
  if (!root.is_object()) throw Error(where, "expected a JSON object with 'info' and 'objects'");
  LerfFrameLabel label;
  try {
    const json& info = RequireMember(root, "info", where);
    const std::string info_where = where + ": info";
    if (!info.is_object()) throw Error(info_where, "expected an object");
    const json& name = RequireMember(info, "name", info_where);
    if (!name.is_string()) throw Error(info_where, "'name' must be a string");
    label.image_name = name.get<std::string>();
    label.width = RequireInt(info, "width", info_where);
    label.height = RequireInt(info, "height", info_where);
    const json& objects = RequireMember(root, "objects", where);
    if (!objects.is_array()) throw Error(where, "'objects' must be an array");
    for (size_t i = 0; i < objects.size(); ++i)
      label.objects.push_back(ParseObject(objects[i], ObjectWhere(where, i)));
  } catch (const json::exception& e) {
    throw Error(where, std::string("unexpected JSON content: ") + e.what());
  }
  Validate(label, where);
  return label;
}

void WriteLerfLabel(const fs::path& path, const LerfFrameLabel& label) {
  const std::string where = path.string();
  Validate(label, where);
  ordered_json root;
  root["info"] = {{"name", label.image_name}, {"width", label.width}, {"height", label.height}};
  ordered_json objects = ordered_json::array();
  for (const LerfObject& object : label.objects) {
    ordered_json segmentation = ordered_json::array();
    double x0 = object.polygon[0].x, y0 = object.polygon[0].y, x1 = x0, y1 = y0;
    for (const cv::Point2d& p : object.polygon) {
      segmentation.push_back({p.x, p.y});
      x0 = std::min(x0, p.x);
      y0 = std::min(y0, p.y);
      x1 = std::max(x1, p.x);
      y1 = std::max(y1, p.y);
    }
    ordered_json entry;
    entry["category"] = object.category;
    entry["group"] = object.group;
    entry["segmentation"] = std::move(segmentation);
    entry["area"] = ShoelaceArea(object.polygon);
    entry["bbox"] = {x0, y0, x1, y1};
    entry["iscrowd"] = 0;
    objects.push_back(std::move(entry));
  }
  root["objects"] = std::move(objects);
  std::string text;
  try {
    text = root.dump(4) + "\n";
  } catch (const ordered_json::exception& e) {  // e.g. a category that is not valid UTF-8
    throw Error(where, std::string("cannot encode as JSON: ") + e.what());
  }
  WriteFileAtomic(path, text);
}

}  // namespace sg
