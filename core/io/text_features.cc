#include "core/io/text_features.h"

#include <charconv>
#include <cmath>
#include <limits>
#include <nlohmann/json.hpp>
#include <set>
#include <string>
#include <vector>

#include "core/error.h"
#include "core/io/file.h"
#include "core/io/json_file.h"
#include "core/io/npy.h"

namespace fs = std::filesystem;
using nlohmann::ordered_json;

namespace sg {
namespace {

// A row whose norm is already 1 within this is kept bit for bit, so a written file reads back
// exactly; others are divided by their norm.
constexpr double kUnitTolerance = 1e-6;
constexpr double kMinNorm = 1e-6;
// Require() lists at most this many known names.
constexpr size_t kMaxListedNames = 20;

std::string Quoted(const std::string& name) { return "'" + name + "'"; }

// Names must be non-empty and unique.
void CheckNames(const std::vector<std::string>& names, const std::string& where) {
  std::set<std::string> seen;
  for (size_t i = 0; i < names.size(); ++i) {
    if (names[i].empty()) throw Error(where, "name " + std::to_string(i) + " is empty");
    if (!seen.insert(names[i]).second)
      throw Error(where, "name " + Quoted(names[i]) + " appears twice");
  }
}

// Every row finite and non-zero; with `normalise`, rows scaled to unit length.
void CheckRows(const std::vector<std::string>& names, FeatureMatrix* rows, const std::string& where,
               bool normalise) {
  for (Eigen::Index r = 0; r < rows->rows(); ++r) {
    double squared = 0.0;
    for (Eigen::Index c = 0; c < rows->cols(); ++c) {
      const float v = (*rows)(r, c);
      if (!std::isfinite(v))
        throw Error(where, "embedding of " + Quoted(names[r]) + " has a non-finite value at " +
                               std::to_string(c));
      squared += static_cast<double>(v) * v;
    }
    const double norm = std::sqrt(squared);
    if (norm < kMinNorm) throw Error(where, "embedding of " + Quoted(names[r]) + " is zero");
    if (normalise && std::abs(norm - 1.0) > kUnitTolerance)
      for (Eigen::Index c = 0; c < rows->cols(); ++c)
        (*rows)(r, c) = static_cast<float>((*rows)(r, c) / norm);
  }
}

}  // namespace

int TextFeatures::Find(const std::string& name) const {
  for (size_t i = 0; i < names.size(); ++i)
    if (names[i] == name) return static_cast<int>(i);
  return -1;
}

int TextFeatures::Require(const std::string& name, const std::string& where) const {
  const int row = Find(name);
  if (row >= 0) return row;
  std::string known;
  for (size_t i = 0; i < names.size() && i < kMaxListedNames; ++i)
    known += (i ? ", " : "") + Quoted(names[i]);
  if (names.size() > kMaxListedNames)
    known += ", ... (" + std::to_string(names.size() - kMaxListedNames) + " more)";
  if (names.empty()) known = "(none)";
  throw Error(where, "no text embedding for " + Quoted(name) + "; known names: " + known +
                         "; experiments/scripts/encode_text.py adds a text's CLIP embedding to a "
                         "text_features.json");
}

TextFeatures TextFeatures::Subset(const std::vector<std::string>& keep,
                                  const std::string& where) const {
  CheckNames(keep, where);
  TextFeatures out;
  out.names = keep;
  out.embeddings.resize(static_cast<Eigen::Index>(keep.size()), embeddings.cols());
  for (size_t i = 0; i < keep.size(); ++i)
    out.embeddings.row(static_cast<Eigen::Index>(i)) = embeddings.row(Require(keep[i], where));
  return out;
}

TextFeatures ParseTextFeaturesJson(const std::string& text, const std::string& where) {
  // A JSON object with a repeated key would silently keep one value; the parser callback sees
  // every top-level key, so repeats are reported instead.
  std::set<std::string> keys;
  std::string repeated;
  const ordered_json::parser_callback_t callback = [&](int depth, ordered_json::parse_event_t event,
                                                       ordered_json& parsed) {
    if (event == ordered_json::parse_event_t::key && depth == 1 && parsed.is_string() &&
        !keys.insert(parsed.get<std::string>()).second && repeated.empty())
      repeated = parsed.get<std::string>();
    return true;
  };
  const ordered_json root = ParseJson<ordered_json>(text, where, callback);
  if (!repeated.empty()) throw Error(where, "name " + Quoted(repeated) + " appears twice");
  if (!root.is_object())
    throw Error(where, "expected a JSON object mapping each query to its embedding");
  if (root.empty()) throw Error(where, "no text embeddings (empty object)");

  TextFeatures out;
  size_t dim = 0;
  std::vector<float> values;
  for (const auto& [name, vector] : root.items()) {
    if (!vector.is_array() || vector.empty())
      throw Error(where, "embedding of " + Quoted(name) + " must be a non-empty array of numbers");
    if (out.names.empty()) dim = vector.size();
    if (vector.size() != dim)
      throw Error(where, "embedding of " + Quoted(name) + " has " + std::to_string(vector.size()) +
                             " values, the first has " + std::to_string(dim));
    for (size_t c = 0; c < vector.size(); ++c) {
      if (!vector[c].is_number())
        throw Error(where, "embedding of " + Quoted(name) + " value " + std::to_string(c) +
                               " is not a number: " + vector[c].dump());
      // Doubles beyond float range become inf here and are rejected by CheckRows.
      values.push_back(static_cast<float>(vector[c].get<double>()));
    }
    out.names.push_back(name);
  }
  CheckNames(out.names, where);
  out.embeddings = Eigen::Map<const FeatureMatrix>(
      values.data(), static_cast<Eigen::Index>(out.names.size()), static_cast<Eigen::Index>(dim));
  CheckRows(out.names, &out.embeddings, where, /*normalise=*/true);
  return out;
}

TextFeatures ReadTextFeaturesJson(const fs::path& path) {
  return ParseTextFeaturesJson(ReadFileBytes(path), path.string());
}

TextFeatures ReadTextFeaturesNpy(const fs::path& npy_path, const fs::path& names_path) {
  const std::string where = npy_path.string();
  const NpyArray array = ReadNpy(npy_path);
  if (array.dtype != NpyDType::kFloat32 && array.dtype != NpyDType::kFloat16)
    throw Error(where, std::string("expected float32 or float16 embeddings, found dtype ") +
                           NpyDTypeName(array.dtype));
  if (array.shape.size() != 2 || array.shape[0] <= 0 || array.shape[1] <= 0)
    throw Error(where, "expected shape (Q, D) with Q, D > 0, found " + array.ShapeString());

  TextFeatures out;
  const std::string text = ReadFileBytes(names_path);
  size_t start = 0;
  while (start < text.size()) {
    size_t end = text.find('\n', start);
    if (end == std::string::npos) end = text.size();
    std::string line = text.substr(start, end - start);
    if (!line.empty() && line.back() == '\r') line.pop_back();  // CRLF files
    out.names.push_back(line);
    start = end + 1;
  }
  CheckNames(out.names, names_path.string());
  if (static_cast<int64_t>(out.names.size()) != array.shape[0])
    throw Error(names_path, "lists " + std::to_string(out.names.size()) + " names, but " +
                                npy_path.filename().string() + " has " +
                                std::to_string(array.shape[0]) + " embeddings");
  const std::vector<float> values = array.ToFloat();
  out.embeddings = Eigen::Map<const FeatureMatrix>(values.data(), array.shape[0], array.shape[1]);
  CheckRows(out.names, &out.embeddings, where, /*normalise=*/true);
  return out;
}

void WriteTextFeaturesJson(const fs::path& path, const TextFeatures& features) {
  const std::string where = path.string();
  if (features.names.empty()) throw Error(where, "no text embeddings to write");
  if (static_cast<Eigen::Index>(features.names.size()) != features.embeddings.rows())
    throw Error(where, std::to_string(features.names.size()) + " names but " +
                           std::to_string(features.embeddings.rows()) + " embeddings");
  if (features.embeddings.cols() <= 0) throw Error(where, "embedding dimension is 0");
  CheckNames(features.names, where);
  FeatureMatrix rows = features.embeddings;
  CheckRows(features.names, &rows, where, /*normalise=*/false);

  // Shortest text that parses back to the same float (std::to_chars), one query per line.
  std::string out = "{\n";
  char buffer[32];
  for (size_t r = 0; r < features.names.size(); ++r) {
    try {
      out += "  " + ordered_json(features.names[r]).dump() + ": [";
    } catch (const ordered_json::exception& e) {  // a name that is not valid UTF-8
      throw Error(where, "cannot encode name " + std::to_string(r) + ": " + e.what());
    }
    for (Eigen::Index c = 0; c < rows.cols(); ++c) {
      const auto result =
          std::to_chars(buffer, buffer + sizeof(buffer), rows(static_cast<Eigen::Index>(r), c));
      if (c) out += ", ";
      out.append(buffer, result.ptr);
    }
    out += r + 1 < features.names.size() ? "],\n" : "]\n";
  }
  out += "}\n";
  WriteFileAtomic(path, out);
}

}  // namespace sg
