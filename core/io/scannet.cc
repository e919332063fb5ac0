#include "core/io/scannet.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <sstream>

#include "core/error.h"
#include "core/io/file.h"
#include "core/io/image.h"
#include "core/io/ply.h"

namespace fs = std::filesystem;

namespace sg {
namespace {

std::vector<std::string> Split(const std::string& line, char separator) {
  std::vector<std::string> out;
  std::string field;
  std::istringstream in(line);
  while (std::getline(in, field, separator)) out.push_back(field);
  if (!line.empty() && line.back() == separator) out.emplace_back();
  return out;
}

std::vector<std::string> Lines(const std::string& text) {
  std::vector<std::string> lines;
  std::istringstream in(text);
  std::string line;
  while (std::getline(in, line)) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    lines.push_back(line);
  }
  return lines;
}

bool ParseInt(const std::string& s, int* out) {
  if (s.empty()) return false;
  char* end = nullptr;
  const long v = std::strtol(s.c_str(), &end, 10);
  if (*end != '\0' || v < -2147483647L || v > 2147483647L) return false;
  *out = static_cast<int>(v);
  return true;
}

}  // namespace

const std::array<std::string, kScanNetClasses>& ScanNetClassNames() {
  static const std::array<std::string, kScanNetClasses> names = {
      "wall",           "floor",   "cabinet", "bed",     "chair",
      "sofa",           "table",   "door",    "window",  "bookshelf",
      "picture",        "counter", "desk",    "curtain", "refrigerator",
      "shower curtain", "toilet",  "sink",    "bathtub", "otherfurniture"};
  return names;
}

const std::array<int, kScanNetClasses>& ScanNetNyu40Ids() {
  static const std::array<int, kScanNetClasses> ids = {1,  2,  3,  4,  5,  6,  7,  8,  9,  10,
                                                       11, 12, 14, 16, 24, 28, 33, 34, 36, 39};
  return ids;
}

int ScanNetClassOfNyu40(int nyu40) {
  const auto& ids = ScanNetNyu40Ids();
  for (int c = 0; c < kScanNetClasses; ++c)
    if (ids[c] == nyu40) return c;
  return -1;
}

int ScanNetTextRow(const TextFeatures& texts, const std::string& name, const std::string& where) {
  if (texts.Find(name) < 0) {
    std::string joined = name;
    joined.erase(std::remove(joined.begin(), joined.end(), ' '), joined.end());
    if (texts.Find(joined) >= 0) return texts.Find(joined);
  }
  return texts.Require(name, where);
}

Eigen::Matrix4d ReadScanNetMatrix(const fs::path& path) {
  std::vector<std::string> rows;
  for (const std::string& line : Lines(ReadFileBytes(path)))
    if (line.find_first_not_of(" \t") != std::string::npos) rows.push_back(line);
  if (rows.size() != 4)
    throw Error(path, "expected a 4x4 matrix (4 lines of 4 numbers), found " +
                          std::to_string(rows.size()) + " lines");
  Eigen::Matrix4d m;
  for (int r = 0; r < 4; ++r) {
    std::istringstream in(rows[r]);
    std::string token;
    int c = 0;
    while (in >> token) {
      if (c == 4)
        throw Error(path, "expected a 4x4 matrix: line " + std::to_string(r + 1) +
                              " has more than 4 numbers");
      // strtod reads ScanNet's "-inf" and "nan" too.
      char* end = nullptr;
      const double v = std::strtod(token.c_str(), &end);
      if (end == token.c_str() || *end != '\0')
        throw Error(path, "line " + std::to_string(r + 1) + ": '" + token + "' is not a number");
      m(r, c++) = v;
    }
    if (c != 4)
      throw Error(path, "expected a 4x4 matrix: line " + std::to_string(r + 1) + " has " +
                            std::to_string(c) + " numbers");
  }
  return m;
}

void WriteScanNetMatrix(const fs::path& path, const Eigen::Matrix4d& m) {
  std::ostringstream out;
  out.precision(9);
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) out << m(r, c) << (c == 3 ? "\n" : " ");
  WriteFileAtomic(path, out.str());
}

bool IsFinitePose(const Eigen::Matrix4d& camera_to_world) { return camera_to_world.allFinite(); }

ScanNetIntrinsics ReadScanNetIntrinsics(const fs::path& path) {
  const Eigen::Matrix4d m = ReadScanNetMatrix(path);
  if (!m.allFinite()) throw Error(path, "intrinsics hold NaN or infinite values");
  ScanNetIntrinsics k{m(0, 0), m(1, 1), m(0, 2), m(1, 2)};
  if (k.fx <= 0 || k.fy <= 0)
    throw Error(path, "focal lengths must be positive, found fx " + std::to_string(k.fx) + ", fy " +
                          std::to_string(k.fy));
  return k;
}

std::map<int, int> ReadScanNetLabelTsv(const fs::path& path) {
  const std::vector<std::string> lines = Lines(ReadFileBytes(path));
  if (lines.empty()) throw Error(path, "empty file; expected a header with 'id' and 'nyu40id'");
  const std::vector<std::string> header = Split(lines[0], '\t');
  int id_column = -1, nyu40_column = -1;
  for (size_t c = 0; c < header.size(); ++c) {
    if (header[c] == "id") id_column = static_cast<int>(c);
    if (header[c] == "nyu40id") nyu40_column = static_cast<int>(c);
  }
  if (id_column < 0 || nyu40_column < 0)
    throw Error(path, std::string("header has no '") + (id_column < 0 ? "id" : "nyu40id") +
                          "' column (tab-separated, as scannetv2-labels.combined.tsv)");
  std::map<int, int> nyu40_of_raw;
  for (size_t l = 1; l < lines.size(); ++l) {
    if (lines[l].empty()) continue;
    const std::vector<std::string> f = Split(lines[l], '\t');
    const std::string at = "line " + std::to_string(l + 1) + ": ";
    const size_t needed = static_cast<size_t>(std::max(id_column, nyu40_column)) + 1;
    if (f.size() < needed)
      throw Error(path, at + "has " + std::to_string(f.size()) + " columns, the header " +
                            std::to_string(header.size()));
    int id = 0, nyu40 = 0;
    if (!ParseInt(f[id_column], &id) || id < 0)
      throw Error(path, at + "id '" + f[id_column] + "' is not a non-negative integer");
    if (!f[nyu40_column].empty() && (!ParseInt(f[nyu40_column], &nyu40) || nyu40 < 0))
      throw Error(path, at + "nyu40id '" + f[nyu40_column] + "' is not a non-negative integer");
    if (!nyu40_of_raw.emplace(id, nyu40).second)
      throw Error(path, at + "id " + std::to_string(id) + " appears twice");
  }
  return nyu40_of_raw;
}

void WriteScanNetLabelTsv(const fs::path& path, const std::vector<ScanNetLabelRow>& rows) {
  std::string out = "id\traw_category\tcategory\tcount\tnyu40id\tnyu40class\n";
  for (const ScanNetLabelRow& r : rows)
    out += std::to_string(r.id) + "\t" + r.raw_category + "\t" + r.raw_category + "\t1\t" +
           std::to_string(r.nyu40) + "\t" + r.nyu40_class + "\n";
  WriteFileAtomic(path, out);
}

cv::Mat MapScanNetLabels(const cv::Mat& raw, const std::map<int, int>& nyu40_of_raw, int ignore,
                         UnmappedLabels* unmapped) {
  CV_Assert(raw.type() == CV_32S);
  cv::Mat out(raw.size(), CV_32S);
  // Label images hold a few ids each: remember the last one's class.
  int last_raw = -1, last_class = ignore;
  for (int y = 0; y < raw.rows; ++y) {
    const int32_t* in = raw.ptr<int32_t>(y);
    int32_t* o = out.ptr<int32_t>(y);
    for (int x = 0; x < raw.cols; ++x) {
      if (in[x] != last_raw) {
        last_raw = in[x];
        last_class = ignore;
        if (last_raw != 0) {
          const auto it = nyu40_of_raw.find(last_raw);
          if (it != nyu40_of_raw.end()) {
            const int c = ScanNetClassOfNyu40(it->second);
            if (c >= 0) last_class = c;
          } else if (unmapped) {
            unmapped->ids.insert(last_raw);
          }
        }
      }
      if (unmapped && last_raw != 0 && !nyu40_of_raw.count(last_raw)) ++unmapped->pixels;
      o[x] = last_class;
    }
  }
  return out;
}

cv::Mat ReadScanNetDepth(const fs::path& path) {
  const cv::Mat mm = ReadLabelImage(path);  // CV_32S of the 16-bit values
  cv::Mat metres;
  mm.convertTo(metres, CV_32F, 1e-3);
  return metres;
}

void WriteScanNetDepth(const fs::path& path, const cv::Mat& metres) {
  CV_Assert(metres.type() == CV_32F);
  cv::Mat mm;
  metres.convertTo(mm, CV_16U, 1000.0);  // saturates past 65.535 m
  WritePng(path, mm);
}

ScanNetMesh ReadScanNetMesh(const fs::path& path) {
  const PlyVertexTable t = ReadPlyVertexTable(path);
  const std::string where = path.string();
  const int x = t.Require("x", where), y = t.Require("y", where), z = t.Require("z", where);
  const int r = t.Require("red", where), g = t.Require("green", where),
            b = t.Require("blue", where);
  const int label = t.Find("label");
  ScanNetMesh mesh;
  for (size_t v = 0; v < t.count; ++v) {
    mesh.points.emplace_back(t.at(v, x), t.at(v, y), t.at(v, z));
    mesh.colors.emplace_back(t.at(v, r) / 255.0, t.at(v, g) / 255.0, t.at(v, b) / 255.0);
    if (label >= 0) mesh.labels.push_back(static_cast<int>(t.at(v, label)));
  }
  return mesh;
}

void WriteScanNetMesh(const fs::path& path, const ScanNetMesh& mesh) {
  const bool labels = !mesh.labels.empty();
  if (mesh.colors.size() != mesh.points.size() ||
      (labels && mesh.labels.size() != mesh.points.size()))
    throw Error(path, "mesh points, colours and labels differ in number");
  PlyVertexTable t;
  t.names = {"x", "y", "z", "red", "green", "blue", "alpha"};
  t.types = {"float", "float", "float", "uchar", "uchar", "uchar", "uchar"};
  if (labels) {
    t.names.emplace_back("label");
    t.types.emplace_back("ushort");
  }
  t.count = mesh.points.size();
  for (size_t v = 0; v < t.count; ++v) {
    for (int a = 0; a < 3; ++a) t.values.push_back(mesh.points[v][a]);
    for (int a = 0; a < 3; ++a)
      t.values.push_back(std::round(std::clamp(mesh.colors[v][a], 0.0f, 1.0f) * 255.0f));
    t.values.push_back(255);
    if (labels) t.values.push_back(mesh.labels[v]);
  }
  WritePlyVertexTable(path, t);
}

}  // namespace sg
