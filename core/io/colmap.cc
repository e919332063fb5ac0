#include "core/io/colmap.h"

#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <string_view>
#include <type_traits>

#include "core/error.h"
#include "core/io/file.h"

namespace fs = std::filesystem;

namespace sg {
namespace {

struct ModelInfo {
  const char* name;
  int id;
  int num_params;
};

// COLMAP's camera model table (colmap/sensor/models.h); the ids are those stored in cameras.bin.
constexpr ModelInfo kModels[] = {
    {"SIMPLE_PINHOLE", 0, 3},
    {"PINHOLE", 1, 4},
    {"SIMPLE_RADIAL", 2, 4},
    {"RADIAL", 3, 5},
    {"OPENCV", 4, 8},
    {"OPENCV_FISHEYE", 5, 8},
    {"FULL_OPENCV", 6, 12},
    {"FOV", 7, 5},
    {"SIMPLE_RADIAL_FISHEYE", 8, 4},
    {"RADIAL_FISHEYE", 9, 5},
    {"THIN_PRISM_FISHEYE", 10, 12},
};

const ModelInfo* FindModel(std::string_view name) {
  for (const ModelInfo& m : kModels)
    if (name == m.name) return &m;
  return nullptr;
}

const ModelInfo* FindModel(int id) {
  for (const ModelInfo& m : kModels)
    if (id == m.id) return &m;
  return nullptr;
}

std::string Quote(std::string_view s) { return "'" + std::string(s) + "'"; }

// ---------------------------------------------------------------------------------------------
// Checks shared by the readers (with the file and line as `where`) and the writers, so a writer
// never produces a file its reader would refuse.

void CheckCamera(const ColmapCamera& c, const std::string& where) {
  const ModelInfo* m = FindModel(c.model);
  if (!m)
    throw Error(where,
                "camera " + std::to_string(c.id) + ": unknown camera model " + Quote(c.model));
  if (static_cast<int>(c.params.size()) != m->num_params)
    throw Error(where, "camera " + std::to_string(c.id) + ": model " + c.model + " takes " +
                           std::to_string(m->num_params) + " parameters, found " +
                           std::to_string(c.params.size()));
  if (c.width <= 0 || c.height <= 0)
    throw Error(where, "camera " + std::to_string(c.id) + ": image size " +
                           std::to_string(c.width) + "x" + std::to_string(c.height) +
                           " is not positive");
  for (double p : c.params)
    if (!std::isfinite(p))
      throw Error(where, "camera " + std::to_string(c.id) + ": non-finite parameter");
}

void CheckImage(const ColmapImage& im, const std::map<int, ColmapCamera>& cameras,
                const std::string& where) {
  const std::string what = "image " + std::to_string(im.id);
  if (!std::isfinite(im.q.w()) || !std::isfinite(im.q.x()) || !std::isfinite(im.q.y()) ||
      !std::isfinite(im.q.z()) || !im.t.allFinite())
    throw Error(where, what + ": non-finite pose");
  if (im.q.norm() < 1e-12) throw Error(where, what + ": zero quaternion");
  if (!cameras.count(im.camera_id))
    throw Error(where, what + ": camera id " + std::to_string(im.camera_id) + " does not exist");
  if (im.name.empty()) throw Error(where, what + ": empty name");
  // The text reader trims the name, so blanks at its ends would not survive a round trip.
  if (std::isspace(static_cast<unsigned char>(im.name.front())) ||
      std::isspace(static_cast<unsigned char>(im.name.back())))
    throw Error(where, what + ": name " + Quote(im.name) + " starts or ends with a blank");
  if (im.name.find_first_of(std::string("\n\r\0", 3)) != std::string::npos)
    throw Error(where, what + ": name contains a line break or NUL character");
  if (im.points2d.size() != im.point3d_ids.size())
    throw Error(where, what + ": " + std::to_string(im.points2d.size()) + " points2D but " +
                           std::to_string(im.point3d_ids.size()) + " point3D ids");
  for (size_t i = 0; i < im.points2d.size(); ++i) {
    if (!im.points2d[i].allFinite())
      throw Error(where, what + ": point2D " + std::to_string(i) + " is not finite");
    // -1 marks an observation without a 3D point; other negative ids are garbage.
    if (im.point3d_ids[i] < -1)
      throw Error(where, what + ": point2D " + std::to_string(i) + " has invalid point3D id " +
                             std::to_string(im.point3d_ids[i]));
  }
}

void CheckPoint(const ColmapPoint3D& p, const std::map<int, ColmapImage>& images,
                const std::string& where) {
  const std::string what = "point3D " + std::to_string(p.id);
  if (p.id < 0) throw Error(where, what + ": negative id");
  if (!p.xyz.allFinite()) throw Error(where, what + ": non-finite coordinates");
  if (!std::isfinite(p.error)) throw Error(where, what + ": non-finite error");
  for (const auto& [image_id, index] : p.track) {
    const auto it = images.find(image_id);
    if (it == images.end())
      throw Error(where, what + ": track refers to image id " + std::to_string(image_id) +
                             ", which does not exist");
    if (index < 0 || static_cast<size_t>(index) >= it->second.points2d.size())
      throw Error(where, what + ": track refers to point2D " + std::to_string(index) +
                             " of image " + std::to_string(image_id) + ", which has " +
                             std::to_string(it->second.points2d.size()) + " points2D");
  }
}

std::string KeyMismatch(const char* what, int64_t key, int64_t id) {
  return std::string(what) + " stored under key " + std::to_string(key) + " has id " +
         std::to_string(id);
}

void CheckModel(const ColmapModel& model, const fs::path& dir) {
  const std::string cameras = (dir / "cameras").string();
  const std::string images = (dir / "images").string();
  const std::string points = (dir / "points3D").string();
  for (const auto& [id, c] : model.cameras) {
    if (id != c.id) throw Error(cameras, KeyMismatch("camera", id, c.id));
    CheckCamera(c, cameras);
  }
  for (const auto& [id, im] : model.images) {
    if (id != im.id) throw Error(images, KeyMismatch("image", id, im.id));
    CheckImage(im, model.cameras, images);
  }
  for (const auto& [id, p] : model.points) {
    if (id != p.id) throw Error(points, KeyMismatch("point3D", id, p.id));
    CheckPoint(p, model.images, points);
  }
}

// ---------------------------------------------------------------------------------------------
// Text format.

// Whitespace-separated fields of one line, with the file and line number for messages.
class LineFields {
 public:
  LineFields(std::string_view line, std::string where) : s_(line), where_(std::move(where)) {}

  const std::string& where() const { return where_; }
  bool AtEnd() {
    SkipSpace();
    return i_ >= s_.size();
  }
  std::string_view Next(const char* what) {
    SkipSpace();
    if (i_ >= s_.size()) throw Error(where_, std::string("missing ") + what);
    const size_t start = i_;
    while (i_ < s_.size() && !IsSpace(s_[i_])) ++i_;
    return s_.substr(start, i_ - start);
  }
  // Everything left on the line, without surrounding blanks (image names may contain spaces).
  std::string_view Rest() {
    SkipSpace();
    size_t end = s_.size();
    while (end > i_ && IsSpace(s_[end - 1])) --end;
    return s_.substr(i_, end - i_);
  }
  template <typename T>
  T Int(const char* what) {
    std::string_view tok = Next(what);
    if (tok.size() > 1 && tok[0] == '+') tok.remove_prefix(1);
    T v{};
    const auto [end, ec] = std::from_chars(tok.data(), tok.data() + tok.size(), v);
    if (ec == std::errc::result_out_of_range)
      throw Error(where_, std::string(what) + " " + Quote(tok) + " is out of range");
    if (ec != std::errc() || end != tok.data() + tok.size())
      throw Error(where_, std::string(what) + " " + Quote(tok) + " is not an integer");
    return v;
  }
  double Double(const char* what) {
    std::string_view tok = Next(what);
    if (tok.size() > 1 && tok[0] == '+') tok.remove_prefix(1);
    double v = 0;
    const auto [end, ec] = std::from_chars(tok.data(), tok.data() + tok.size(), v);
    if (ec != std::errc() || end != tok.data() + tok.size())
      throw Error(where_, std::string(what) + " " + Quote(tok) + " is not a number");
    if (!std::isfinite(v)) throw Error(where_, std::string(what) + " is not finite");
    return v;
  }

 private:
  static bool IsSpace(char c) {
    return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f';
  }
  void SkipSpace() {
    while (i_ < s_.size() && IsSpace(s_[i_])) ++i_;
  }

  std::string_view s_;
  std::string where_;
  size_t i_ = 0;
};

// Lines of a text file held in memory, numbered from 1.
class LineReader {
 public:
  LineReader(std::string_view bytes, std::string name) : s_(bytes), name_(std::move(name)) {}

  // The next line (without its line break); false at the end of the file.
  bool NextRaw(std::string_view* line) {
    if (pos_ >= s_.size()) return false;
    const size_t nl = s_.find('\n', pos_);
    const size_t end = nl == std::string_view::npos ? s_.size() : nl;
    *line = s_.substr(pos_, end - pos_);
    if (!line->empty() && line->back() == '\r') line->remove_suffix(1);
    pos_ = nl == std::string_view::npos ? s_.size() : nl + 1;
    ++number_;
    return true;
  }
  // The next line that is neither blank nor a # comment.
  bool NextData(std::string_view* line) {
    while (NextRaw(line)) {
      const size_t first = line->find_first_not_of(" \t\r");
      if (first != std::string_view::npos && (*line)[first] != '#') return true;
    }
    return false;
  }
  std::string Where() const { return name_ + ":" + std::to_string(number_); }

 private:
  std::string_view s_;
  std::string name_;
  size_t pos_ = 0;
  int number_ = 0;
};

void ParseCamerasText(const fs::path& path, ColmapModel* model) {
  const std::string bytes = ReadFileBytes(path);
  LineReader lines(bytes, path.string());
  std::string_view line;
  while (lines.NextData(&line)) {
    LineFields f(line, lines.Where());
    ColmapCamera c;
    c.id = f.Int<int>("camera id");
    c.model = std::string(f.Next("camera model"));
    const ModelInfo* m = FindModel(c.model);
    if (!m) throw Error(f.where(), "unknown camera model " + Quote(c.model));
    c.width = f.Int<int>("width");
    c.height = f.Int<int>("height");
    while (!f.AtEnd()) c.params.push_back(f.Double("camera parameter"));
    CheckCamera(c, f.where());
    if (!model->cameras.try_emplace(c.id, std::move(c)).second)
      throw Error(f.where(), "camera id " + std::to_string(c.id) + " appears twice");
  }
}

void ParseImagesText(const fs::path& path, ColmapModel* model) {
  const std::string bytes = ReadFileBytes(path);
  LineReader lines(bytes, path.string());
  std::string_view line;
  while (lines.NextData(&line)) {
    LineFields f(line, lines.Where());
    ColmapImage im;
    im.id = f.Int<int>("image id");
    const double qw = f.Double("QW"), qx = f.Double("QX"), qy = f.Double("QY"), qz = f.Double("QZ");
    im.q = Eigen::Quaterniond(qw, qx, qy, qz);
    for (int k = 0; k < 3; ++k) im.t[k] = f.Double("translation");
    im.camera_id = f.Int<int>("camera id");
    im.name = std::string(f.Rest());
    if (im.name.empty()) throw Error(f.where(), "missing image name");
    // The second line of an image holds its observations and is present even when empty, so it
    // is read as is rather than skipped like a blank line; a missing last line means no points.
    std::string_view points_line;
    if (lines.NextRaw(&points_line)) {
      LineFields p(points_line, lines.Where());
      while (!p.AtEnd()) {
        const double x = p.Double("point2D x");
        const double y = p.Double("point2D y");
        im.points2d.emplace_back(x, y);
        im.point3d_ids.push_back(p.Int<int64_t>("point3D id"));
      }
    }
    CheckImage(im, model->cameras, f.where());
    if (!model->images.try_emplace(im.id, std::move(im)).second)
      throw Error(f.where(), "image id " + std::to_string(im.id) + " appears twice");
  }
}

void ParsePointsText(const fs::path& path, ColmapModel* model) {
  const std::string bytes = ReadFileBytes(path);
  LineReader lines(bytes, path.string());
  std::string_view line;
  while (lines.NextData(&line)) {
    LineFields f(line, lines.Where());
    ColmapPoint3D p;
    p.id = f.Int<int64_t>("point3D id");
    for (int k = 0; k < 3; ++k) p.xyz[k] = f.Double("coordinate");
    for (int k = 0; k < 3; ++k) {
      const int c = f.Int<int>("colour");
      if (c < 0 || c > 255)
        throw Error(f.where(), "colour " + std::to_string(c) + " is outside 0..255");
      p.rgb[k] = static_cast<uint8_t>(c);
    }
    p.error = f.Double("error");
    while (!f.AtEnd()) {
      const int image_id = f.Int<int>("track image id");
      const int index = f.Int<int>("track point2D index");
      p.track.emplace_back(image_id, index);
    }
    CheckPoint(p, model->images, f.where());
    if (!model->points.try_emplace(p.id, std::move(p)).second)
      throw Error(f.where(), "point3D id " + std::to_string(p.id) + " appears twice");
  }
}

// Appends doubles with 17 significant digits, enough to read back the same value.
void AppendDouble(std::string* out, double v) {
  char buf[32];
  const int n = std::snprintf(buf, sizeof(buf), "%.17g", v);
  out->append(buf, static_cast<size_t>(n));
}

// For the informative header comments COLMAP writes.
std::string Mean(size_t total, size_t count) {
  return std::to_string(count ? static_cast<double>(total) / static_cast<double>(count) : 0.0);
}

// ---------------------------------------------------------------------------------------------
// Binary format (little-endian, as COLMAP writes it on every platform it supports).

class BinaryReader {
 public:
  BinaryReader(std::string_view bytes, std::string name) : s_(bytes), name_(std::move(name)) {}

  const std::string& name() const { return name_; }
  size_t Remaining() const { return s_.size() - pos_; }
  template <typename T>
  T Read(const char* what) {
    static_assert(std::is_trivially_copyable_v<T>);
    if (Remaining() < sizeof(T))
      throw Error(name_, std::string("truncated while reading ") + what + " at byte " +
                             std::to_string(pos_));
    T v;
    std::memcpy(&v, s_.data() + pos_, sizeof(T));
    pos_ += sizeof(T);
    return v;
  }
  std::string ReadCString(const char* what) {
    const size_t end = s_.find('\0', pos_);
    if (end == std::string_view::npos)
      throw Error(name_, std::string("truncated while reading ") + what + " at byte " +
                             std::to_string(pos_));
    std::string v(s_.substr(pos_, end - pos_));
    pos_ = end + 1;
    return v;
  }
  // A count read from the file, refused when its records (at least `min_record` bytes each) could
  // not fit in the rest of the file, so a garbled count cannot trigger a huge allocation.
  uint64_t Count(const char* what, size_t min_record) {
    const uint64_t n = Read<uint64_t>(what);
    if (n > Remaining() / min_record)
      throw Error(name_, std::string(what) + " " + std::to_string(n) + " needs at least " +
                             std::to_string(min_record) + " bytes each but only " +
                             std::to_string(Remaining()) + " bytes remain (truncated or corrupt)");
    return n;
  }
  void ExpectEnd() const {
    if (Remaining() != 0)
      throw Error(name_, std::to_string(Remaining()) + " unexpected bytes after the last record");
  }

 private:
  std::string_view s_;
  std::string name_;
  size_t pos_ = 0;
};

class BinaryWriter {
 public:
  template <typename T>
  void Write(T v) {
    static_assert(std::is_trivially_copyable_v<T>);
    out_.append(reinterpret_cast<const char*>(&v), sizeof(T));
  }
  void WriteCString(const std::string& s) { out_.append(s.c_str(), s.size() + 1); }
  const std::string& bytes() const { return out_; }

 private:
  std::string out_;
};

// Smallest encoded sizes, used to bound counts read from the files.
constexpr size_t kMinCameraBytes = 4 + 4 + 8 + 8;
constexpr size_t kMinImageBytes = 4 + 7 * 8 + 4 + 1 + 8;
constexpr size_t kPoint2DBytes = 8 + 8 + 8;
constexpr size_t kMinPoint3DBytes = 8 + 3 * 8 + 3 + 8 + 8;
constexpr size_t kTrackElementBytes = 4 + 4;

int ToIntSize(uint64_t v, const char* what, const std::string& where) {
  if (v > static_cast<uint64_t>(std::numeric_limits<int>::max()))
    throw Error(where, std::string(what) + " " + std::to_string(v) + " is too large");
  return static_cast<int>(v);
}

void ParseCamerasBinary(const fs::path& path, ColmapModel* model) {
  const std::string bytes = ReadFileBytes(path);
  BinaryReader r(bytes, path.string());
  const uint64_t n = r.Count("camera count", kMinCameraBytes);
  for (uint64_t i = 0; i < n; ++i) {
    ColmapCamera c;
    c.id = r.Read<int32_t>("camera id");
    const int32_t model_id = r.Read<int32_t>("camera model id");
    const ModelInfo* m = FindModel(model_id);
    if (!m)
      throw Error(r.name(), "camera " + std::to_string(c.id) + ": unknown camera model id " +
                                std::to_string(model_id));
    c.model = m->name;
    c.width = ToIntSize(r.Read<uint64_t>("width"), "width", r.name());
    c.height = ToIntSize(r.Read<uint64_t>("height"), "height", r.name());
    c.params.resize(static_cast<size_t>(m->num_params));
    for (double& p : c.params) p = r.Read<double>("camera parameters");
    CheckCamera(c, r.name());
    if (!model->cameras.try_emplace(c.id, std::move(c)).second)
      throw Error(r.name(), "camera id " + std::to_string(c.id) + " appears twice");
  }
  r.ExpectEnd();
}

void ParseImagesBinary(const fs::path& path, ColmapModel* model) {
  const std::string bytes = ReadFileBytes(path);
  BinaryReader r(bytes, path.string());
  const uint64_t n = r.Count("image count", kMinImageBytes);
  for (uint64_t i = 0; i < n; ++i) {
    ColmapImage im;
    im.id = r.Read<int32_t>("image id");
    const double qw = r.Read<double>("quaternion"), qx = r.Read<double>("quaternion"),
                 qy = r.Read<double>("quaternion"), qz = r.Read<double>("quaternion");
    im.q = Eigen::Quaterniond(qw, qx, qy, qz);
    for (int k = 0; k < 3; ++k) im.t[k] = r.Read<double>("translation");
    im.camera_id = r.Read<int32_t>("camera id");
    im.name = r.ReadCString("image name");
    const uint64_t num_points = r.Count("points2D count", kPoint2DBytes);
    im.points2d.resize(num_points);
    im.point3d_ids.resize(num_points);
    for (uint64_t k = 0; k < num_points; ++k) {
      im.points2d[k].x() = r.Read<double>("point2D x");
      im.points2d[k].y() = r.Read<double>("point2D y");
      im.point3d_ids[k] = r.Read<int64_t>("point3D id");  // COLMAP's uint64 "invalid" reads as -1
    }
    CheckImage(im, model->cameras, r.name());
    if (!model->images.try_emplace(im.id, std::move(im)).second)
      throw Error(r.name(), "image id " + std::to_string(im.id) + " appears twice");
  }
  r.ExpectEnd();
}

void ParsePointsBinary(const fs::path& path, ColmapModel* model) {
  const std::string bytes = ReadFileBytes(path);
  BinaryReader r(bytes, path.string());
  const uint64_t n = r.Count("point3D count", kMinPoint3DBytes);
  for (uint64_t i = 0; i < n; ++i) {
    ColmapPoint3D p;
    const uint64_t id = r.Read<uint64_t>("point3D id");
    if (id > static_cast<uint64_t>(std::numeric_limits<int64_t>::max()))
      throw Error(r.name(), "point3D id " + std::to_string(id) + " is too large");
    p.id = static_cast<int64_t>(id);
    for (int k = 0; k < 3; ++k) p.xyz[k] = r.Read<double>("point3D coordinates");
    for (int k = 0; k < 3; ++k) p.rgb[k] = r.Read<uint8_t>("point3D colour");
    p.error = r.Read<double>("point3D error");
    const uint64_t track_length = r.Count("track length", kTrackElementBytes);
    p.track.resize(track_length);
    for (auto& [image_id, index] : p.track) {
      image_id = r.Read<int32_t>("track image id");
      index = r.Read<int32_t>("track point2D index");
    }
    CheckPoint(p, model->images, r.name());
    if (!model->points.try_emplace(p.id, std::move(p)).second)
      throw Error(r.name(), "point3D id " + std::to_string(p.id) + " appears twice");
  }
  r.ExpectEnd();
}

void RequireFolder(const fs::path& dir) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) throw Error(dir, "COLMAP model folder not found");
}

}  // namespace

ColmapModel ReadColmapText(const fs::path& dir) {
  RequireFolder(dir);
  ColmapModel model;
  ParseCamerasText(dir / "cameras.txt", &model);
  ParseImagesText(dir / "images.txt", &model);
  ParsePointsText(dir / "points3D.txt", &model);
  return model;
}

ColmapModel ReadColmapBinary(const fs::path& dir) {
  RequireFolder(dir);
  ColmapModel model;
  ParseCamerasBinary(dir / "cameras.bin", &model);
  ParseImagesBinary(dir / "images.bin", &model);
  ParsePointsBinary(dir / "points3D.bin", &model);
  return model;
}

ColmapModel ReadColmapModel(const fs::path& dir) {
  RequireFolder(dir);
  auto complete = [&](const char* ext) {
    std::error_code ec;
    for (const char* stem : {"cameras", "images", "points3D"})
      if (!fs::is_regular_file(dir / (std::string(stem) + ext), ec)) return false;
    return true;
  };
  if (complete(".bin")) return ReadColmapBinary(dir);
  if (complete(".txt")) return ReadColmapText(dir);
  throw Error(dir,
              "no complete COLMAP model: expected cameras, images and points3D all as .bin "
              "or all as .txt (a COLMAP run usually puts them in sparse/0)");
}

void WriteColmapText(const ColmapModel& model, const fs::path& dir) {
  CheckModel(model, dir);
  std::string cameras =
      "# Camera list with one line of data per camera:\n"
      "#   CAMERA_ID, MODEL, WIDTH, HEIGHT, PARAMS[]\n"
      "# Number of cameras: " +
      std::to_string(model.cameras.size()) + "\n";
  for (const auto& [id, c] : model.cameras) {
    cameras += std::to_string(id) + " " + c.model + " " + std::to_string(c.width) + " " +
               std::to_string(c.height);
    for (double p : c.params) {
      cameras += ' ';
      AppendDouble(&cameras, p);
    }
    cameras += '\n';
  }

  size_t observations = 0;
  for (const auto& [id, im] : model.images) observations += im.points2d.size();
  std::string images =
      "# Image list with two lines of data per image:\n"
      "#   IMAGE_ID, QW, QX, QY, QZ, TX, TY, TZ, CAMERA_ID, NAME\n"
      "#   POINTS2D[] as (X, Y, POINT3D_ID)\n"
      "# Number of images: " +
      std::to_string(model.images.size()) +
      ", mean observations per image: " + Mean(observations, model.images.size()) + "\n";
  for (const auto& [id, im] : model.images) {
    images += std::to_string(id);
    for (double v : {im.q.w(), im.q.x(), im.q.y(), im.q.z(), im.t.x(), im.t.y(), im.t.z()}) {
      images += ' ';
      AppendDouble(&images, v);
    }
    images += " " + std::to_string(im.camera_id) + " " + im.name + "\n";
    for (size_t k = 0; k < im.points2d.size(); ++k) {
      if (k) images += ' ';
      AppendDouble(&images, im.points2d[k].x());
      images += ' ';
      AppendDouble(&images, im.points2d[k].y());
      images += " " + std::to_string(im.point3d_ids[k]);
    }
    images += '\n';
  }

  size_t track_total = 0;
  for (const auto& [id, p] : model.points) track_total += p.track.size();
  std::string points =
      "# 3D point list with one line of data per point:\n"
      "#   POINT3D_ID, X, Y, Z, R, G, B, ERROR, TRACK[] as (IMAGE_ID, POINT2D_IDX)\n"
      "# Number of points: " +
      std::to_string(model.points.size()) +
      ", mean track length: " + Mean(track_total, model.points.size()) + "\n";
  for (const auto& [id, p] : model.points) {
    points += std::to_string(id);
    for (int k = 0; k < 3; ++k) {
      points += ' ';
      AppendDouble(&points, p.xyz[k]);
    }
    for (int k = 0; k < 3; ++k) points += " " + std::to_string(p.rgb[k]);
    points += ' ';
    AppendDouble(&points, p.error);
    for (const auto& [image_id, index] : p.track)
      points += " " + std::to_string(image_id) + " " + std::to_string(index);
    points += '\n';
  }

  WriteFileAtomic(dir / "cameras.txt", cameras);
  WriteFileAtomic(dir / "images.txt", images);
  WriteFileAtomic(dir / "points3D.txt", points);
}

void WriteColmapBinary(const ColmapModel& model, const fs::path& dir) {
  CheckModel(model, dir);
  BinaryWriter cameras;
  cameras.Write<uint64_t>(model.cameras.size());
  for (const auto& [id, c] : model.cameras) {
    cameras.Write<int32_t>(id);
    cameras.Write<int32_t>(FindModel(c.model)->id);
    cameras.Write<uint64_t>(static_cast<uint64_t>(c.width));
    cameras.Write<uint64_t>(static_cast<uint64_t>(c.height));
    for (double p : c.params) cameras.Write<double>(p);
  }

  BinaryWriter images;
  images.Write<uint64_t>(model.images.size());
  for (const auto& [id, im] : model.images) {
    images.Write<int32_t>(id);
    for (double v : {im.q.w(), im.q.x(), im.q.y(), im.q.z(), im.t.x(), im.t.y(), im.t.z()})
      images.Write<double>(v);
    images.Write<int32_t>(im.camera_id);
    images.WriteCString(im.name);
    images.Write<uint64_t>(im.points2d.size());
    for (size_t k = 0; k < im.points2d.size(); ++k) {
      images.Write<double>(im.points2d[k].x());
      images.Write<double>(im.points2d[k].y());
      images.Write<int64_t>(im.point3d_ids[k]);
    }
  }

  BinaryWriter points;
  points.Write<uint64_t>(model.points.size());
  for (const auto& [id, p] : model.points) {
    points.Write<uint64_t>(static_cast<uint64_t>(id));
    for (int k = 0; k < 3; ++k) points.Write<double>(p.xyz[k]);
    for (int k = 0; k < 3; ++k) points.Write<uint8_t>(p.rgb[k]);
    points.Write<double>(p.error);
    points.Write<uint64_t>(p.track.size());
    for (const auto& [image_id, index] : p.track) {
      points.Write<int32_t>(image_id);
      points.Write<int32_t>(index);
    }
  }

  WriteFileAtomic(dir / "cameras.bin", cameras.bytes());
  WriteFileAtomic(dir / "images.bin", images.bytes());
  WriteFileAtomic(dir / "points3D.bin", points.bytes());
}

Camera ToPinholeCamera(const ColmapCamera& camera, const std::string& where) {
  const std::string what = "camera " + std::to_string(camera.id);
  size_t expected = 0;
  if (camera.model == "PINHOLE")
    expected = 4;
  else if (camera.model == "SIMPLE_PINHOLE")
    expected = 3;
  else
    throw Error(where, what + " uses the camera model " + camera.model +
                           ", which is unsupported (only PINHOLE and SIMPLE_PINHOLE); undistort "
                           "the images first, e.g. with `colmap image_undistorter`");
  if (camera.params.size() != expected)
    throw Error(where, what + ": model " + camera.model + " takes " + std::to_string(expected) +
                           " parameters, found " + std::to_string(camera.params.size()));
  for (double p : camera.params)
    if (!std::isfinite(p)) throw Error(where, what + ": non-finite parameter");
  if (camera.width <= 0 || camera.height <= 0)
    throw Error(where, what + ": image size is not positive");
  Camera c;
  c.width = camera.width;
  c.height = camera.height;
  if (expected == 4) {
    c.fx = camera.params[0];
    c.fy = camera.params[1];
    c.cx = camera.params[2];
    c.cy = camera.params[3];
  } else {
    c.fx = c.fy = camera.params[0];
    c.cx = camera.params[1];
    c.cy = camera.params[2];
  }
  if (!(c.fx > 0) || !(c.fy > 0)) throw Error(where, what + ": focal length is not positive");
  return c;
}

}  // namespace sg
