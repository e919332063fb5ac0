#include "experiments/pipeline/query.h"

#include <algorithm>
#include <cmath>
#include <iostream>

#include "core/error.h"
#include "core/io/checkpoint.h"
#include "core/model/language_field.h"
#include "core/model/stage1_renderer.h"
#include "core/model/superg_weights.h"
#include "experiments/pipeline/stage3.h"

namespace fs = std::filesystem;

namespace sg {

size_t LanguageScene::bytes() const {
  size_t b = language.size() * sizeof(float);
  for (const ParameterStore* s : {&run.stage1, &run.stage2})
    for (int t = 0; t < s->NumTensors(); ++t)
      b += static_cast<size_t>(s->Get(t).size()) * sizeof(double);
  const SuperGSet& g = run.superg;
  b += (g.superg_of_anchor.size() + g.instance_of_superg.size() + g.part_of_superg.size()) *
           sizeof(int) +
       (g.centres.size() + g.instance.size() + g.hierarchical.size()) * sizeof(float);
  return b;
}

void LoadLanguageScene(const fs::path& run, LanguageScene* out) {
  LoadSuperGRun(run, &out->run);
  const fs::path path = Stage3CheckpointPath(run);
  if (!fs::exists(path)) throw Error(path, "missing: run `supergseg train --stage 3` first");
  ParameterStore stage3;
  const CheckpointInfo info = ReadCheckpoint(path, &stage3);
  if (info.stage != 3) throw Error(path, "is not a stage-3 checkpoint");
  // The language map is rendered through the association stage 3 was trained with.
  const auto association = info.metadata.find("association");
  if (association != info.metadata.end()) ChooseAssociation(association->second, &out->run.superg);
  const std::vector<std::string> names = stage3.Names();
  if (std::find(names.begin(), names.end(), LanguageField::kFeatures) == names.end())
    throw Error(path, std::string("lacks ") + LanguageField::kFeatures);
  const TensorView f = stage3.Get(LanguageField::kFeatures);
  if (f.rows != out->run.superg.num_superg)
    throw Error(path, "has " + std::to_string(f.rows) + " SuperG features for " +
                          std::to_string(out->run.superg.num_superg) + " SuperGs");
  out->language = TensorAsFloat(f);
  if (!out->language.allFinite()) throw Error(path, "non-finite language feature");
  out->support.assign(out->language.rows(), 0.0f);
  if (std::find(names.begin(), names.end(), LanguageField::kSupport) != names.end()) {
    const TensorView support = stage3.Get(LanguageField::kSupport);
    if (support.rows == f.rows)
      for (int j = 0; j < support.rows; ++j) out->support[j] = static_cast<float>(support.data[j]);
  }
}

std::vector<float> Relevance(const RowMatrix<float>& language, const Eigen::VectorXf& query,
                             const RowMatrix<float>& negatives, float temperature) {
  if (query.size() != language.cols())
    throw Error("query", "text embedding has " + std::to_string(query.size()) +
                             " dimensions, the language features " +
                             std::to_string(language.cols()));
  const Eigen::VectorXf positive = language * query;
  std::vector<float> relevance(positive.data(), positive.data() + positive.size());
  if (negatives.rows() == 0) return relevance;
  const RowMatrix<float> negative = language * negatives.transpose();
  for (Eigen::Index j = 0; j < language.rows(); ++j) {
    float worst = 1;
    for (Eigen::Index n = 0; n < negatives.rows(); ++n)  // softmax of two = logistic of the gap
      worst =
          std::min(worst, 1.0f / (1.0f + std::exp(temperature * (negative(j, n) - positive[j]))));
    relevance[j] = worst;
  }
  return relevance;
}

RowMatrix<float> RelevanceNegatives(const TextFeatures& texts, const Config& config) {
  std::vector<int> rows;
  std::string missing;
  for (const std::string& name : config.GetStringList("query.relevance_negatives")) {
    const int r = texts.Find(name);
    if (r >= 0)
      rows.push_back(r);
    else
      missing += (missing.empty() ? "" : ", ") + name;
  }
  if (!missing.empty())
    std::cout << "query: no text embedding for the relevance negatives " << missing
              << "; they are left out\n";
  RowMatrix<float> n(rows.size(), texts.embeddings.cols());
  for (size_t k = 0; k < rows.size(); ++k) n.row(k) = texts.embeddings.row(rows[k]).cast<float>();
  return n;
}

SelectionOptions SelectionOptions::FromConfig(const Config& config) {
  SelectionOptions o;
  o.mode = config.GetString("query.selection");
  o.prior_support = config.GetDouble("query.selection_prior_support");
  return o;
}

QueryOptions QueryOptions::FromConfig(const Config& config) {
  QueryOptions o;
  o.alpha_threshold = config.GetDouble("query.alpha_threshold");
  o.relevance_temperature = static_cast<float>(config.GetDouble("query.relevance_temperature"));
  o.selection = SelectionOptions::FromConfig(config);
  return o;
}

namespace {

// The instance group of highest shrunk mean relevance (SelectionOptions::mode "instance").
int MostRelevantInstance(const LanguageScene& scene, const std::vector<float>& relevance,
                         double prior_support) {
  const SuperGSet& g = scene.run.superg;
  std::vector<float> weight = scene.support;
  if (weight.size() != relevance.size()) weight.assign(relevance.size(), 0.0f);
  std::vector<float> sorted = weight;
  std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
  double median = sorted[sorted.size() / 2];
  if (!(median > 0))
    std::fill(weight.begin(), weight.end(), 1.0f), median = 1;  // no support recorded: plain means
  const double prior = prior_support * median;
  std::vector<double> sum(g.num_instances, 0.5 * prior), total(g.num_instances, prior);
  for (int j = 0; j < g.num_superg; ++j) {
    sum[g.instance_of_superg[j]] += double(weight[j]) * relevance[j];
    total[g.instance_of_superg[j]] += weight[j];
  }
  int best = 0;
  for (int i = 1; i < g.num_instances; ++i)
    if (sum[i] * total[best] > sum[best] * total[i]) best = i;
  return best;
}

}  // namespace

namespace {

// The selection of instance group `instance` with its most relevant SuperG `superg`.
TextSelection GroupSelection(const SuperGSet& g, const std::vector<float>& relevance, int instance,
                             int superg) {
  TextSelection s;
  s.instance = instance;
  s.superg = superg;
  s.relevance = relevance[superg];
  std::vector<uint8_t> chosen(g.num_superg, 0);
  for (int j = 0; j < g.num_superg; ++j)
    if (g.instance_of_superg[j] == instance) chosen[j] = 1, ++s.superg_count;
  s.keep_anchor.resize(g.superg_of_anchor.size());
  for (size_t a = 0; a < g.superg_of_anchor.size(); ++a)
    s.keep_anchor[a] = chosen[g.superg_of_anchor[a]];
  return s;
}

void CheckRelevance(const SuperGSet& g, const std::vector<float>& relevance) {
  if (static_cast<int>(relevance.size()) != g.num_superg || relevance.empty())
    throw Error("query", "one relevance per SuperG expected");
}

}  // namespace

std::vector<TextSelection> SelectAllAbove(const LanguageScene& scene,
                                          const std::vector<float>& relevance, float threshold) {
  const SuperGSet& g = scene.run.superg;
  CheckRelevance(g, relevance);
  std::vector<int> best(g.num_instances, -1);  // per instance, its most relevant SuperG
  for (int j = 0; j < g.num_superg; ++j) {
    int& b = best[g.instance_of_superg[j]];
    if (b < 0 || relevance[j] > relevance[b]) b = j;
  }
  std::vector<int> passing;
  for (int i = 0; i < g.num_instances; ++i)
    if (best[i] >= 0 && relevance[best[i]] > threshold) passing.push_back(i);
  std::stable_sort(passing.begin(), passing.end(),
                   [&](int a, int b) { return relevance[best[a]] > relevance[best[b]]; });
  std::vector<TextSelection> out;
  for (const int i : passing) out.push_back(GroupSelection(g, relevance, i, best[i]));
  return out;
}

TextSelection SelectByRelevance(const LanguageScene& scene, const std::vector<float>& relevance,
                                const SelectionOptions& options) {
  const SuperGSet& g = scene.run.superg;
  CheckRelevance(g, relevance);
  if (options.mode != "superg" && options.mode != "instance")
    throw Error("query.selection", "must be superg or instance, got '" + options.mode + "'");
  if (!(options.prior_support > 0)) throw Error("query.selection_prior_support", "must be > 0");
  int superg = -1, instance = -1;
  if (options.mode == "superg") {
    superg =
        static_cast<int>(std::max_element(relevance.begin(), relevance.end()) - relevance.begin());
    instance = g.instance_of_superg[superg];
  } else {
    instance = MostRelevantInstance(scene, relevance, options.prior_support);
    for (int j = 0; j < g.num_superg; ++j)
      if (g.instance_of_superg[j] == instance && (superg < 0 || relevance[j] > relevance[superg]))
        superg = j;
  }
  return GroupSelection(g, relevance, instance, superg);
}

cv::Mat SelectionMask(const ParameterStore& stage1, const std::vector<uint8_t>& keep,
                      const raster::RasterCamera& camera, double alpha_threshold) {
  std::vector<float> alpha;
  RenderAnchorValues(stage1, camera, RowMatrix<float>::Zero(keep.size(), 1), nullptr, &keep,
                     &alpha);
  cv::Mat m(camera.height, camera.width, CV_8U);
  for (size_t k = 0; k < alpha.size(); ++k) m.data[k] = alpha[k] > alpha_threshold;
  return m;
}

cv::Mat VisibleSelectionMask(const ParameterStore& stage1, const std::vector<uint8_t>& keep,
                             const raster::RasterCamera& camera, double alpha_threshold) {
  // One channel, 1 on the selection: its blend weight in the whole scene.
  RowMatrix<float> indicator(keep.size(), 1);
  for (size_t a = 0; a < keep.size(); ++a) indicator(a, 0) = keep[a] ? 1.0f : 0.0f;
  const std::vector<float> weight = RenderAnchorValues(stage1, camera, indicator);
  cv::Mat m(camera.height, camera.width, CV_8U);
  for (size_t k = 0; k < weight.size(); ++k) m.data[k] = weight[k] > alpha_threshold;
  return m;
}

cv::Mat SemanticMap(const LanguageScene& scene, const raster::RasterCamera& camera,
                    const RowMatrix<float>& classes) {
  if (classes.cols() != scene.language.cols() || classes.rows() == 0)
    throw Error("semantic map", "class embeddings must match the language feature size");
  const SuperGSet& g = scene.run.superg;
  const SuperGWeights w =
      RenderSuperGWeights(scene.run.stage1, g.association, g.num_superg, camera);
  const RowMatrix<float> scores = w.Apply<float>(scene.language * classes.transpose());
  cv::Mat labels(camera.height, camera.width, CV_32S, cv::Scalar(-1));
  for (int r = 0; r < w.rows(); ++r) {
    Eigen::Index best;
    scores.row(r).maxCoeff(&best);
    labels.ptr<int>()[w.pixels[r]] = static_cast<int>(best);
  }
  return labels;
}

TextFeatures QueryTextFeatures(const Dataset& d, const fs::path& path) {
  if (!path.empty()) {
    if (path.extension() == ".json") return ReadTextFeaturesJson(path);
    throw Error(path, "text features must be a text_features.json (query text -> 512-d embedding)");
  }
  if (!d.text_features)
    throw Error(d.root / "text_features.json", "missing: pass --text-features FILE");
  return *d.text_features;
}

}  // namespace sg
