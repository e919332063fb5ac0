#include "core/io/semantic_labels.h"

#include <cstdint>
#include <nlohmann/json.hpp>
#include <set>
#include <string>

#include "core/error.h"
#include "core/io/file.h"
#include "core/io/image.h"
#include "core/io/json_file.h"

namespace fs = std::filesystem;
using nlohmann::ordered_json;

namespace sg {
namespace {

// Labels are stored in 16-bit PNGs at most.
constexpr int64_t kMaxLabel = 65535;

void ValidateClassMap(const ClassMap& map, const std::string& where) {
  if (map.classes.empty()) throw Error(where, "'classes' is empty");
  std::set<std::string> seen;
  for (size_t i = 0; i < map.classes.size(); ++i) {
    if (map.classes[i].empty())
      throw Error(where, "class " + std::to_string(i) + " has an empty name");
    if (!seen.insert(map.classes[i]).second)
      throw Error(where, "class '" + map.classes[i] + "' appears twice");
  }
  const int64_t num_classes = static_cast<int64_t>(map.classes.size());
  if (map.ignore_label < num_classes || map.ignore_label > kMaxLabel)
    throw Error(where, "ignore_label " + std::to_string(map.ignore_label) + " must be in [" +
                           std::to_string(num_classes) + ", " + std::to_string(kMaxLabel) +
                           "] (not a class id, and storable in a 16-bit PNG)");
}

// Every pixel must be a class id or the ignore label; CV_32S input.
void CheckLabels(const cv::Mat& labels, const ClassMap& map, const std::string& where) {
  const int num_classes = static_cast<int>(map.classes.size());
  for (int y = 0; y < labels.rows; ++y) {
    const int32_t* row = labels.ptr<int32_t>(y);
    for (int x = 0; x < labels.cols; ++x) {
      const int32_t v = row[x];
      if ((v < 0 || v >= num_classes) && v != map.ignore_label)
        throw Error(where, "pixel (x=" + std::to_string(x) + ", y=" + std::to_string(y) +
                               ") has label " + std::to_string(v) + ", which is neither a class " +
                               "id in [0, " + std::to_string(num_classes) +
                               ") nor the ignore label " + std::to_string(map.ignore_label));
    }
  }
}

}  // namespace

int ClassMap::Find(const std::string& name) const {
  for (size_t i = 0; i < classes.size(); ++i)
    if (classes[i] == name) return static_cast<int>(i);
  return -1;
}

ClassMap ReadClassMap(const fs::path& path) {
  const std::string where = path.string();
  const ordered_json root = ReadJsonFile<ordered_json>(path);
  if (!root.is_object()) throw Error(where, "expected an object with 'classes' and 'ignore_label'");
  ClassMap map;
  const auto classes = root.find("classes");
  if (classes == root.end()) throw Error(where, "missing key 'classes'");
  if (!classes->is_array()) throw Error(where, "'classes' must be an array of names");
  for (size_t i = 0; i < classes->size(); ++i) {
    if (!(*classes)[i].is_string())
      throw Error(where,
                  "classes[" + std::to_string(i) + "] is not a string: " + (*classes)[i].dump());
    map.classes.push_back((*classes)[i].get<std::string>());
  }
  const auto ignore = root.find("ignore_label");
  if (ignore == root.end()) throw Error(where, "missing key 'ignore_label'");
  if (!ignore->is_number_integer() ||
      (ignore->is_number_unsigned()
           ? ignore->get<uint64_t>() > static_cast<uint64_t>(kMaxLabel)
           : ignore->get<int64_t>() < 0 || ignore->get<int64_t>() > kMaxLabel))
    throw Error(where, "'ignore_label' must be an integer in [0, 65535], found " + ignore->dump());
  map.ignore_label = ignore->get<int>();
  ValidateClassMap(map, where);
  return map;
}

void WriteClassMap(const fs::path& path, const ClassMap& map) {
  const std::string where = path.string();
  ValidateClassMap(map, where);
  ordered_json root;
  root["classes"] = map.classes;
  root["ignore_label"] = map.ignore_label;
  std::string text;
  try {
    text = root.dump(2) + "\n";
  } catch (const ordered_json::exception& e) {  // a name that is not valid UTF-8
    throw Error(where, std::string("cannot encode as JSON: ") + e.what());
  }
  WriteFileAtomic(path, text);
}

cv::Mat ReadSemanticLabels(const fs::path& path, const ClassMap& map) {
  ValidateClassMap(map, path.string() + " (class map)");
  const cv::Mat labels = ReadLabelImage(path);
  CheckLabels(labels, map, path.string());
  return labels;
}

void WriteSemanticLabels(const fs::path& path, const cv::Mat& labels, const ClassMap& map) {
  const std::string where = path.string();
  ValidateClassMap(map, where + " (class map)");
  if (labels.empty() || labels.channels() != 1)
    throw Error(where, "labels must be a non-empty single-channel image");
  cv::Mat ids;
  if (labels.depth() == CV_32S)
    ids = labels;
  else if (labels.depth() == CV_8U || labels.depth() == CV_16U)
    labels.convertTo(ids, CV_32S);
  else
    throw Error(where, "labels must be CV_32S (or CV_8U/CV_16U)");
  CheckLabels(ids, map, where);
  // WritePng stores CV_32S as 8-bit when every value fits, else 16-bit.
  WritePng(path, ids);
}

}  // namespace sg
