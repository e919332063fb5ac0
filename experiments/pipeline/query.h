// Open-vocabulary queries on a trained run (`supergseg query`, `supergseg eval`).
//
// 3D object selection (OpenGaussian's LERF-OVS protocol): the relevance of every
// SuperG's language feature to the text, the best SuperG and the SuperGs of its instance group,
// and the mask of their Gaussians rendered alone, alpha > query.alpha_threshold. The rendering of
// the selection alone includes what other objects hide (amodal); the visible variant renders the
// whole scene and keeps the pixels where the selection's blend weight passes the same threshold.
//
// 2D semantic segmentation (ScanNet protocol): the rendered language map, per pixel the class
// whose text embedding has the highest cosine. The map is W F (core/model/superg_weights.h), and
// the argmax of cosines over classes needs only W (F Cᵀ), never the 512 channels.
#pragma once

#include <filesystem>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "core/config/config.h"
#include "core/io/text_features.h"
#include "experiments/pipeline/stage2.h"
#include "rasterizer/rasterizer.h"

namespace sg {

// What queries read, loaded once: both models, the SuperGs and their language features.
struct LanguageScene {
  SuperGRun run;
  RowMatrix<float> language;  // S x D, unit rows
  std::vector<float>
      support;           // per SuperG: its summed supervised blend weight (LanguageField::kSupport)
  size_t bytes() const;  // the scene state kept in memory
};
void LoadLanguageScene(const std::filesystem::path& run, LanguageScene* out);

// LERF's relevance, per SuperG: min over the negatives of the softmax of (t cos_query, t cos_neg)
// at the query; without negatives, the cosine itself.
std::vector<float> Relevance(const RowMatrix<float>& language, const Eigen::VectorXf& query,
                             const RowMatrix<float>& negatives, float temperature);

// The embeddings of query.relevance_negatives found in `texts`; a notice names those missing.
RowMatrix<float> RelevanceNegatives(const TextFeatures& texts, const Config& config);

struct TextSelection {
  int superg = -1, instance = -1;
  float relevance = 0;
  int superg_count = 0;              // SuperGs selected (the instance group)
  std::vector<uint8_t> keep_anchor;  // per anchor
};
// How a text query picks its instance group (query.selection).
struct SelectionOptions {
  // "superg": the most relevant SuperG and its instance group (OpenGaussian's protocol, the paper).
  // "instance": the instance group of highest support-weighted mean relevance, each group's mean
  // taken with a prior of `prior_support` median-support SuperGs at relevance 0.5 (a feature no
  // closer to the query than to the negatives). A barely supervised SuperG, whose feature is the
  // decoder's guess, then cannot carry a query alone, while a small object seen in many pixels can.
  std::string mode = "superg";
  double prior_support = 1.0;
  static SelectionOptions FromConfig(const Config& config);  // query.selection*
};

// The settings a text query or a click is answered with.
struct QueryOptions {
  double alpha_threshold = 0.7;      // query.alpha_threshold: a rendered mask's pixels
  float relevance_temperature = 10;  // query.relevance_temperature
  SelectionOptions selection;
  static QueryOptions FromConfig(const Config& config);
};

// The chosen instance group; `superg` is its most relevant SuperG.
TextSelection SelectByRelevance(const LanguageScene& scene, const std::vector<float>& relevance,
                                const SelectionOptions& options = {});

// Every instance group whose most relevant SuperG has relevance above `threshold`, most relevant
// first, each as the "superg" mode selects it (its most relevant SuperG and the whole group): the
// paper appendix's semantic-level retrieval, several objects for one description.
std::vector<TextSelection> SelectAllAbove(const LanguageScene& scene,
                                          const std::vector<float>& relevance, float threshold);

// CV_8U 0/1 masks: the selection rendered alone (the protocol's mask, amodal), and its visible
// pixels in the whole scene.
cv::Mat SelectionMask(const ParameterStore& stage1, const std::vector<uint8_t>& keep_anchor,
                      const raster::RasterCamera& camera, double alpha_threshold);
cv::Mat VisibleSelectionMask(const ParameterStore& stage1, const std::vector<uint8_t>& keep_anchor,
                             const raster::RasterCamera& camera, double alpha_threshold);

// CV_32S class per pixel (row of `classes`), -1 where no Gaussian is drawn.
cv::Mat SemanticMap(const LanguageScene& scene, const raster::RasterCamera& camera,
                    const RowMatrix<float>& classes);

// Text features for queries: `path` when given, else the scene's text_features.json.
TextFeatures QueryTextFeatures(const Dataset& dataset, const std::filesystem::path& path);

}  // namespace sg
