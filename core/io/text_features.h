// Text-query embeddings: OpenGaussian's `text_features.json` (an object mapping query text to a
// 512-d embedding), or an .npy (Q, D) with a names file (one name per line).
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "core/io/langsplat.h"

namespace sg {

struct TextFeatures {
  std::vector<std::string> names;  // in file order
  FeatureMatrix embeddings;        // names.size() x D, rows L2-normalised on read

  int Find(const std::string& name) const;  // -1 when absent
  // Row of `name`; throws an error listing the known names when absent.
  int Require(const std::string& name, const std::string& where) const;
  TextFeatures Subset(const std::vector<std::string>& keep, const std::string& where) const;
};

TextFeatures ReadTextFeaturesJson(const std::filesystem::path& path);
TextFeatures ReadTextFeaturesNpy(const std::filesystem::path& npy_path,
                                 const std::filesystem::path& names_path);
void WriteTextFeaturesJson(const std::filesystem::path& path, const TextFeatures& features);
// Parses JSON text (used by the reader above and by the embedded vocabulary); `where` names it.
TextFeatures ParseTextFeaturesJson(const std::string& text, const std::string& where);

}  // namespace sg
