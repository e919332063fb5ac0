#include "core/io/ply.h"

#include <cmath>
#include <cstdint>
#include <cstring>
#include <map>
#include <string_view>

#include "core/error.h"
#include "core/io/file.h"

namespace sg {
namespace {

#if defined(__BYTE_ORDER__) && __BYTE_ORDER__ != __ORDER_LITTLE_ENDIAN__
#error "The PLY reader and writer copy floats as they are in memory and need a little-endian host"
#endif

constexpr double kShC0 = 0.28209479177387814;  // Y_0^0 = 1 / (2 sqrt(pi))

// f_rest entries per Gaussian for SH degrees 0..3.
constexpr int kRestCounts[] = {0, 9, 24, 45};

int RestCount(int sh_degree) { return kRestCounts[sh_degree]; }

// The standard property names in the order 3DGS writes them, for `rest` f_rest entries.
std::vector<std::string> StandardNames(int rest) {
  std::vector<std::string> names = {"x", "y", "z", "nx", "ny", "nz", "f_dc_0", "f_dc_1", "f_dc_2"};
  for (int i = 0; i < rest; ++i) names.push_back("f_rest_" + std::to_string(i));
  for (const char* n :
       {"opacity", "scale_0", "scale_1", "scale_2", "rot_0", "rot_1", "rot_2", "rot_3"})
    names.push_back(n);
  return names;
}

bool IsStandardName(const std::string& name) {
  static const std::vector<std::string> fixed = StandardNames(0);
  for (const std::string& n : fixed)
    if (n == name) return true;
  return name.rfind("f_rest_", 0) == 0;
}

// Where one property of a vertex lives: the array (T is float or const float), its row width and
// the column.
template <typename T>
struct Column {
  T* data;
  size_t width;
  size_t column;
};

// The columns of `cloud` (GaussianCloud or const GaussianCloud, arrays already sized) in the
// standard order followed by the extras. `normals` is passed separately so a writer can supply
// zeros for a cloud without normals.
template <typename T, typename Cloud>
std::vector<Column<T>> ColumnsOf(Cloud& cloud, T* normals) {
  const size_t rest = static_cast<size_t>(RestCount(cloud.sh_degree));
  const size_t extras = cloud.extra_names.size();
  std::vector<Column<T>> cols;
  for (size_t k = 0; k < 3; ++k) cols.push_back({cloud.positions.data(), 3, k});
  for (size_t k = 0; k < 3; ++k) cols.push_back({normals, 3, k});
  for (size_t k = 0; k < 3; ++k) cols.push_back({cloud.sh_dc.data(), 3, k});
  for (size_t k = 0; k < rest; ++k) cols.push_back({cloud.sh_rest.data(), rest, k});
  cols.push_back({cloud.opacity_logits.data(), 1, 0});
  for (size_t k = 0; k < 3; ++k) cols.push_back({cloud.log_scales.data(), 3, k});
  for (size_t k = 0; k < 4; ++k) cols.push_back({cloud.rotations.data(), 4, k});
  for (size_t k = 0; k < extras; ++k) cols.push_back({cloud.extra.data(), extras, k});
  return cols;
}

struct Property {
  std::string type;
  std::string name;
};

struct Element {
  std::string name;
  uint64_t count = 0;
  std::vector<Property> properties;
};

// Header lines up to and including end_header; `data_offset` is where the binary data begins.
std::vector<Element> ParseHeader(std::string_view bytes, const std::string& where,
                                 size_t* data_offset) {
  size_t pos = 0;
  int line_number = 0;
  auto next_line = [&](std::string_view* line) {
    if (pos >= bytes.size()) return false;
    const size_t nl = bytes.find('\n', pos);
    if (nl == std::string_view::npos) return false;  // a header line always ends with \n
    *line = bytes.substr(pos, nl - pos);
    if (!line->empty() && line->back() == '\r') line->remove_suffix(1);
    pos = nl + 1;
    ++line_number;
    return true;
  };
  auto fields = [](std::string_view line) {
    std::vector<std::string> out;
    size_t i = 0;
    while (i < line.size()) {
      while (i < line.size() && (line[i] == ' ' || line[i] == '\t')) ++i;
      const size_t start = i;
      while (i < line.size() && line[i] != ' ' && line[i] != '\t') ++i;
      if (i > start) out.emplace_back(line.substr(start, i - start));
    }
    return out;
  };

  std::string_view line;
  if (!next_line(&line) || line != "ply")
    throw Error(where, "not a PLY file (no 'ply' magic line)");
  bool have_format = false;
  std::vector<Element> elements;
  while (true) {
    if (!next_line(&line)) throw Error(where, "truncated PLY header (no end_header line)");
    const std::string at = "header line " + std::to_string(line_number) + ": ";
    const std::vector<std::string> f = fields(line);
    if (f.empty()) continue;
    if (f[0] == "end_header") break;
    if (f[0] == "comment" || f[0] == "obj_info") continue;
    if (f[0] == "format") {
      if (f.size() != 3) throw Error(where, at + "malformed format line");
      if (f[1] == "ascii" || f[1] == "binary_big_endian")
        throw Error(where, "PLY format '" + f[1] +
                               "' is not supported (only binary_little_endian, as 3DGS writes)");
      if (f[1] != "binary_little_endian" || f[2] != "1.0")
        throw Error(where, at + "unknown PLY format '" + f[1] + " " + f[2] + "'");
      have_format = true;
    } else if (f[0] == "element") {
      if (f.size() != 3) throw Error(where, at + "malformed element line");
      Element e;
      e.name = f[1];
      const std::string& count = f[2];
      if (count.empty() || count.size() > 19 ||
          count.find_first_not_of("0123456789") != std::string::npos)
        throw Error(where, at + "element count '" + count + "' is not a non-negative integer");
      e.count = std::stoull(count);
      elements.push_back(std::move(e));
    } else if (f[0] == "property") {
      if (elements.empty()) throw Error(where, at + "property before any element");
      if (f.size() >= 2 && f[1] == "list")
        elements.back().properties.push_back({"list", f.size() >= 5 ? f[4] : ""});
      else if (f.size() == 3)
        elements.back().properties.push_back({f[1], f[2]});
      else
        throw Error(where, at + "malformed property line");
    } else {
      throw Error(where, at + "unknown header keyword '" + f[0] + "'");
    }
  }
  if (!have_format) throw Error(where, "PLY header has no format line");
  *data_offset = pos;
  return elements;
}

// The scalar types of the PLY specification, under both their old and their sized names.
enum class Scalar { kInt8, kUint8, kInt16, kUint16, kInt32, kUint32, kFloat32, kFloat64, kUnknown };

Scalar ScalarOf(const std::string& type) {
  static const std::map<std::string, Scalar> kTypes = {
      {"char", Scalar::kInt8},      {"int8", Scalar::kInt8},       {"uchar", Scalar::kUint8},
      {"uint8", Scalar::kUint8},    {"short", Scalar::kInt16},     {"int16", Scalar::kInt16},
      {"ushort", Scalar::kUint16},  {"uint16", Scalar::kUint16},   {"int", Scalar::kInt32},
      {"int32", Scalar::kInt32},    {"uint", Scalar::kUint32},     {"uint32", Scalar::kUint32},
      {"float", Scalar::kFloat32},  {"float32", Scalar::kFloat32}, {"double", Scalar::kFloat64},
      {"float64", Scalar::kFloat64}};
  const auto it = kTypes.find(type);
  return it == kTypes.end() ? Scalar::kUnknown : it->second;
}

size_t SizeOf(Scalar s) {
  switch (s) {
    case Scalar::kInt8:
    case Scalar::kUint8:
      return 1;
    case Scalar::kInt16:
    case Scalar::kUint16:
      return 2;
    case Scalar::kInt32:
    case Scalar::kUint32:
    case Scalar::kFloat32:
      return 4;
    case Scalar::kFloat64:
      return 8;
    case Scalar::kUnknown:
      break;
  }
  return 0;
}

template <typename T>
double Load(const char* p) {
  T v;
  std::memcpy(&v, p, sizeof(T));
  return static_cast<double>(v);
}

double LoadScalar(const char* p, Scalar s) {
  switch (s) {
    case Scalar::kInt8:
      return Load<int8_t>(p);
    case Scalar::kUint8:
      return Load<uint8_t>(p);
    case Scalar::kInt16:
      return Load<int16_t>(p);
    case Scalar::kUint16:
      return Load<uint16_t>(p);
    case Scalar::kInt32:
      return Load<int32_t>(p);
    case Scalar::kUint32:
      return Load<uint32_t>(p);
    case Scalar::kFloat32:
      return Load<float>(p);
    case Scalar::kFloat64:
      return Load<double>(p);
    case Scalar::kUnknown:
      break;
  }
  return 0;
}

template <typename T>
void Store(double v, std::string* out) {
  const T x = static_cast<T>(v);
  out->append(reinterpret_cast<const char*>(&x), sizeof(T));
}

// Whether `v` is representable in `s` (integers exactly, floats finite).
bool Fits(double v, Scalar s) {
  auto integral = [&](double lo, double hi) { return v == std::floor(v) && v >= lo && v <= hi; };
  switch (s) {
    case Scalar::kInt8:
      return integral(-128, 127);
    case Scalar::kUint8:
      return integral(0, 255);
    case Scalar::kInt16:
      return integral(-32768, 32767);
    case Scalar::kUint16:
      return integral(0, 65535);
    case Scalar::kInt32:
      return integral(-2147483648.0, 2147483647.0);
    case Scalar::kUint32:
      return integral(0, 4294967295.0);
    case Scalar::kFloat32:
    case Scalar::kFloat64:
      return std::isfinite(v);
    case Scalar::kUnknown:
      break;
  }
  return false;
}

void StoreScalar(double v, Scalar s, std::string* out) {
  switch (s) {
    case Scalar::kInt8:
      return Store<int8_t>(v, out);
    case Scalar::kUint8:
      return Store<uint8_t>(v, out);
    case Scalar::kInt16:
      return Store<int16_t>(v, out);
    case Scalar::kUint16:
      return Store<uint16_t>(v, out);
    case Scalar::kInt32:
      return Store<int32_t>(v, out);
    case Scalar::kUint32:
      return Store<uint32_t>(v, out);
    case Scalar::kFloat32:
      return Store<float>(v, out);
    case Scalar::kFloat64:
      return Store<double>(v, out);
    case Scalar::kUnknown:
      break;
  }
}

}  // namespace

void GaussianCloud::Validate(const std::string& where) const {
  if (sh_degree < 0 || sh_degree > 3)
    throw Error(where, "SH degree " + std::to_string(sh_degree) + " is outside 0..3");
  const size_t n = size();
  auto expect = [&](const std::vector<float>& a, size_t width, const char* what) {
    if (a.size() != width * n)
      throw Error(where, std::string(what) + " has " + std::to_string(a.size()) + " values, " +
                             "expected " + std::to_string(width) + " x " + std::to_string(n) +
                             " Gaussians");
  };
  expect(positions, 3, "positions");
  // Empty normals stand for zeros (3DGS never uses them).
  if (!normals.empty()) expect(normals, 3, "normals");
  expect(sh_dc, 3, "sh_dc");
  expect(sh_rest, static_cast<size_t>(RestCount(sh_degree)), "sh_rest");
  expect(log_scales, 3, "log_scales");
  expect(rotations, 4, "rotations");
  expect(extra, extra_names.size(), "extra");
}

GaussianCloud ReadGaussianPly(const std::filesystem::path& path) {
  const std::string where = path.string();
  const std::string bytes = ReadFileBytes(path);
  size_t offset = 0;
  const std::vector<Element> elements = ParseHeader(bytes, where, &offset);

  // Elements after the vertex element (e.g. faces written by a mesh tool) are ignored; one before
  // it would have to be parsed to find the vertex data, which no Gaussian-splatting tool needs.
  if (elements.empty()) throw Error(where, "PLY file has no 'vertex' element");
  if (elements[0].name != "vertex")
    throw Error(where, "PLY element '" + elements[0].name +
                           "' comes before 'vertex'; only files whose first element is 'vertex' "
                           "are supported");
  const Element& vertex = elements[0];

  // Map the file's properties onto the cloud by name.
  std::map<std::string, size_t> index;  // name -> position in the file's vertex record
  for (size_t i = 0; i < vertex.properties.size(); ++i) {
    const Property& p = vertex.properties[i];
    if (p.type != "float" && p.type != "float32")
      throw Error(where, "vertex property '" + p.name + "' has type '" + p.type +
                             "'; only float properties are supported");
    if (!index.emplace(p.name, i).second)
      throw Error(where, "vertex property '" + p.name + "' appears twice");
  }
  int rest = 0;
  while (index.count("f_rest_" + std::to_string(rest))) ++rest;
  GaussianCloud cloud;
  cloud.sh_degree = -1;
  for (int d = 0; d <= 3; ++d)
    if (RestCount(d) == rest) cloud.sh_degree = d;
  if (cloud.sh_degree < 0)
    throw Error(where, "found " + std::to_string(rest) +
                           " f_rest properties; expected 0, 9, 24 or 45 (SH degree 0..3)");
  const bool has_normals = index.count("nx") || index.count("ny") || index.count("nz");
  const std::vector<std::string> standard = StandardNames(rest);
  std::vector<bool> used(vertex.properties.size(), false);
  for (const std::string& name : standard) {
    const auto it = index.find(name);
    if (it != index.end())
      used[it->second] = true;
    else if (has_normals || (name != "nx" && name != "ny" && name != "nz"))
      throw Error(where, "vertex property '" + name + "' is missing");
  }
  for (size_t i = 0; i < vertex.properties.size(); ++i) {
    if (used[i]) continue;
    const std::string& name = vertex.properties[i].name;
    // An f_rest after a gap in the numbering would otherwise silently become an extra.
    if (name.rfind("f_rest_", 0) == 0)
      throw Error(where, "vertex property '" + name + "' is not part of f_rest_0..f_rest_" +
                             std::to_string(rest - 1) + " (numbering has a gap)");
    cloud.extra_names.push_back(name);
  }

  if (vertex.properties.empty()) throw Error(where, "vertex element has no properties");
  const size_t record = 4 * vertex.properties.size();
  const size_t available = bytes.size() - offset;
  if (vertex.count > available / record)
    throw Error(where, "truncated: the header declares " + std::to_string(vertex.count) +
                           " vertices of " + std::to_string(record) + " bytes, but only " +
                           std::to_string(available) + " bytes follow the header");
  const size_t n = static_cast<size_t>(vertex.count);
  if (elements.size() == 1 && available != n * record)
    throw Error(where, "the header declares " + std::to_string(n) + " vertices of " +
                           std::to_string(record) + " bytes, but " + std::to_string(available) +
                           " bytes follow the header (wrong vertex count?)");

  cloud.positions.resize(3 * n);
  cloud.normals.assign(3 * n, 0.0f);  // stay zero when the file has no normals
  cloud.sh_dc.resize(3 * n);
  cloud.sh_rest.resize(static_cast<size_t>(rest) * n);
  cloud.opacity_logits.resize(n);
  cloud.log_scales.resize(3 * n);
  cloud.rotations.resize(4 * n);
  cloud.extra.resize(cloud.extra_names.size() * n);
  const std::vector<Column<float>> columns = ColumnsOf(cloud, cloud.normals.data());

  // Destination column of each property, in file order.
  std::vector<Column<float>> dest(vertex.properties.size());
  {
    std::vector<std::string> names = standard;
    names.insert(names.end(), cloud.extra_names.begin(), cloud.extra_names.end());
    for (size_t c = 0; c < names.size(); ++c) {
      const auto it = index.find(names[c]);
      if (it != index.end()) dest[it->second] = columns[c];
    }
  }
  const char* data = bytes.data() + offset;
  for (size_t v = 0; v < n; ++v) {
    const char* rec = data + v * record;
    for (size_t p = 0; p < dest.size(); ++p) {
      float value;
      std::memcpy(&value, rec + 4 * p, 4);
      if (!std::isfinite(value))
        throw Error(where, "vertex " + std::to_string(v) + ": property '" +
                               vertex.properties[p].name + "' is " +
                               (std::isnan(value) ? "NaN" : "infinite"));
      dest[p].data[v * dest[p].width + dest[p].column] = value;
    }
  }
  return cloud;
}

void WriteGaussianPly(const std::filesystem::path& path, const GaussianCloud& cloud) {
  const std::string where = path.string();
  cloud.Validate(where);
  for (size_t i = 0; i < cloud.extra_names.size(); ++i) {
    const std::string& name = cloud.extra_names[i];
    if (name.empty() || name.find_first_of(" \t\r\n") != std::string::npos)
      throw Error(where, "extra property name '" + name + "' is empty or contains blanks");
    if (IsStandardName(name))
      throw Error(where, "extra property name '" + name + "' clashes with a standard 3DGS name");
    for (size_t j = 0; j < i; ++j)
      if (cloud.extra_names[j] == name)
        throw Error(where, "extra property name '" + name + "' appears twice");
  }

  const size_t n = cloud.size();
  std::vector<std::string> names = StandardNames(RestCount(cloud.sh_degree));
  names.insert(names.end(), cloud.extra_names.begin(), cloud.extra_names.end());
  std::string out =
      "ply\nformat binary_little_endian 1.0\nelement vertex " + std::to_string(n) + "\n";
  for (const std::string& name : names) out += "property float " + name + "\n";
  out += "end_header\n";

  const std::vector<float> zeros(cloud.normals.empty() ? 3 * n : 0, 0.0f);
  const std::vector<Column<const float>> columns =
      ColumnsOf(cloud, cloud.normals.empty() ? zeros.data() : cloud.normals.data());
  const size_t header = out.size();
  out.resize(header + n * 4 * columns.size());
  char* dst = out.data() + header;
  for (size_t v = 0; v < n; ++v)
    for (size_t c = 0; c < columns.size(); ++c) {
      const float value = columns[c].data[v * columns[c].width + columns[c].column];
      // Refused here because the reader would refuse the file.
      if (!std::isfinite(value))
        throw Error(where, "vertex " + std::to_string(v) + ": property '" + names[c] + "' is " +
                               (std::isnan(value) ? "NaN" : "infinite"));
      std::memcpy(dst, &value, 4);
      dst += 4;
    }
  WriteFileAtomic(path, out);
}

int PlyVertexTable::Find(const std::string& name) const {
  for (size_t i = 0; i < names.size(); ++i)
    if (names[i] == name) return static_cast<int>(i);
  return -1;
}

int PlyVertexTable::Require(const std::string& name, const std::string& where) const {
  const int c = Find(name);
  if (c < 0) throw Error(where, "vertex property '" + name + "' is missing");
  return c;
}

PlyVertexTable ReadPlyVertexTable(const std::filesystem::path& path) {
  const std::string where = path.string();
  const std::string bytes = ReadFileBytes(path);
  size_t offset = 0;
  const std::vector<Element> elements = ParseHeader(bytes, where, &offset);
  if (elements.empty() || elements[0].name != "vertex")
    throw Error(where, "PLY file's first element is not 'vertex'");
  const Element& vertex = elements[0];
  if (vertex.properties.empty()) throw Error(where, "vertex element has no properties");
  PlyVertexTable table;
  std::vector<Scalar> kinds;
  size_t record = 0;
  for (const Property& p : vertex.properties) {
    const Scalar kind = ScalarOf(p.type);
    if (kind == Scalar::kUnknown)
      throw Error(where, "vertex property '" + p.name + "' has type '" + p.type +
                             "'; only scalar properties are supported in vertices");
    if (table.Find(p.name) >= 0)
      throw Error(where, "vertex property '" + p.name + "' appears twice");
    table.names.push_back(p.name);
    table.types.push_back(p.type);
    kinds.push_back(kind);
    record += SizeOf(kind);
  }
  const size_t available = bytes.size() - offset;
  if (vertex.count > available / record)
    throw Error(where, "truncated: the header declares " + std::to_string(vertex.count) +
                           " vertices of " + std::to_string(record) + " bytes, but only " +
                           std::to_string(available) + " bytes follow the header");
  table.count = static_cast<size_t>(vertex.count);
  table.values.resize(table.count * kinds.size());
  const char* data = bytes.data() + offset;
  for (size_t v = 0; v < table.count; ++v) {
    for (size_t c = 0; c < kinds.size(); ++c) {
      const double value = LoadScalar(data, kinds[c]);
      if (!std::isfinite(value))
        throw Error(where, "vertex " + std::to_string(v) + ": property '" + table.names[c] +
                               "' is " + (std::isnan(value) ? "NaN" : "infinite"));
      table.values[v * kinds.size() + c] = value;
      data += SizeOf(kinds[c]);
    }
  }
  return table;
}

void WritePlyVertexTable(const std::filesystem::path& path, const PlyVertexTable& table) {
  const std::string where = path.string();
  if (table.types.size() != table.names.size() ||
      table.values.size() != table.count * table.names.size())
    throw Error(where, "vertex table sizes disagree (names, types, values)");
  std::vector<Scalar> kinds;
  std::string out =
      "ply\nformat binary_little_endian 1.0\nelement vertex " + std::to_string(table.count) + "\n";
  for (size_t c = 0; c < table.names.size(); ++c) {
    kinds.push_back(ScalarOf(table.types[c]));
    if (kinds.back() == Scalar::kUnknown)
      throw Error(where, "unknown PLY type '" + table.types[c] + "'");
    out += "property " + table.types[c] + " " + table.names[c] + "\n";
  }
  out += "element face 0\nproperty list uchar int vertex_indices\nend_header\n";
  for (size_t v = 0; v < table.count; ++v)
    for (size_t c = 0; c < kinds.size(); ++c) {
      const double value = table.values[v * kinds.size() + c];
      if (!Fits(value, kinds[c]))
        throw Error(where, "vertex " + std::to_string(v) + ": property '" + table.names[c] +
                               "' value " + std::to_string(value) + " does not fit type '" +
                               table.types[c] + "'");
      StoreScalar(value, kinds[c], &out);
    }
  WriteFileAtomic(path, out);
}

float RgbToShDc(float rgb) { return static_cast<float>((rgb - 0.5) / kShC0); }

}  // namespace sg
