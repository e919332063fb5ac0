#include "core/synthetic/sam_simulator.h"

#include <algorithm>
#include <map>
#include <numeric>
#include <random>

#include "core/error.h"

namespace sg::synthetic {
namespace {

// A segment of one level: its label in the level's label map and the names it mixes.
struct Segment {
  std::map<std::string, double> names;  // name -> pixel weight
};

// Relabels each pixel within `reach` of a boundary with the label `reach` pixels away in a random
// axis direction, with probability p.
cv::Mat JitterBoundaries(const cv::Mat& labels, double p, int reach, std::mt19937_64& rng) {
  cv::Mat out = labels.clone();
  std::uniform_real_distribution<double> u(0, 1);
  std::uniform_int_distribution<int> pick(0, 3);
  const int dx[4] = {1, -1, 0, 0}, dy[4] = {0, 0, 1, -1};
  for (int y = 0; y < labels.rows; ++y)
    for (int x = 0; x < labels.cols; ++x) {
      const int k = pick(rng);
      const int nx = x + reach * dx[k], ny = y + reach * dy[k];
      const bool roll = u(rng) < p;
      if (nx < 0 || ny < 0 || nx >= labels.cols || ny >= labels.rows) continue;
      const int other = labels.at<int>(ny, nx);
      if (roll && other != labels.at<int>(y, x)) out.at<int>(y, x) = other;
    }
  return out;
}

// Splits a segment by a random line through its centroid; returns the new label's pixels count.
void Split(cv::Mat* labels, int label, int new_label, std::mt19937_64& rng) {
  double cx = 0, cy = 0, n = 0;
  for (int y = 0; y < labels->rows; ++y)
    for (int x = 0; x < labels->cols; ++x)
      if (labels->at<int>(y, x) == label) {
        cx += x;
        cy += y;
        ++n;
      }
  if (n == 0) return;
  cx /= n;
  cy /= n;
  const double a = std::uniform_real_distribution<double>(0, 3.14159265358979)(rng);
  const double nx = std::cos(a), ny = std::sin(a);
  for (int y = 0; y < labels->rows; ++y)
    for (int x = 0; x < labels->cols; ++x)
      if (labels->at<int>(y, x) == label && (x - cx) * nx + (y - cy) * ny > 0)
        labels->at<int>(y, x) = new_label;
}

}  // namespace

Eigen::VectorXf ModalityGapDirection(const TextFeatures& vocabulary, uint64_t seed) {
  const int dim = static_cast<int>(vocabulary.embeddings.cols());
  std::mt19937_64 rng(seed ^ 0x6a09e667f3bcc908ULL);
  std::normal_distribution<float> normal(0, 1);
  Eigen::VectorXf g(dim);
  for (int k = 0; k < dim; ++k) g[k] = normal(rng);
  // Gram-Schmidt against the vocabulary (twice, for numerical safety).
  Eigen::MatrixXf basis = vocabulary.embeddings.transpose();  // dim x names
  Eigen::HouseholderQR<Eigen::MatrixXf> qr(basis);
  const Eigen::MatrixXf Q = qr.householderQ() * Eigen::MatrixXf::Identity(dim, basis.cols());
  for (int pass = 0; pass < 2; ++pass) g -= Q * (Q.transpose() * g);
  return g.normalized();
}

LanguageMasks SimulateSam(const SceneLayout& layout, const RenderedView& render,
                          const TextFeatures& vocabulary, const Eigen::VectorXf& gap_direction,
                          const SamFaults& faults, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0, 1);
  const int H = render.object_ids.rows, W = render.object_ids.cols;
  const double small = faults.small_fraction * H * W;
  // SAM's boundary errors grow with the image: about one pixel at 320 pixels across.
  const int reach = std::max(1, static_cast<int>(std::lround(W / 320.0)));
  const int num_objects = static_cast<int>(layout.objects.size());

  // Base label maps: whole objects (levels default and l) and parts (levels s and m). A label
  // is an index into `segments`, which records the names each label carries.
  std::vector<Segment> segments;
  auto new_segment = [&](const std::string& name) {
    segments.push_back(Segment{{{name, 0.0}}});
    return static_cast<int>(segments.size()) - 1;
  };
  std::vector<int> object_label(num_objects);
  for (int o = 0; o < num_objects; ++o) object_label[o] = new_segment(layout.objects[o].category);
  std::vector<int> part_label(layout.parts.size());
  for (size_t p = 0; p < layout.parts.size(); ++p)
    part_label[p] = new_segment(layout.parts[p].name);

  cv::Mat whole(H, W, CV_32S, cv::Scalar(-1)), parts(H, W, CV_32S, cv::Scalar(-1));
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      const int o = render.object_ids.at<int>(y, x);
      if (o < 0) continue;
      whole.at<int>(y, x) = object_label[o];
      const bool has_parts = layout.objects[o].parts.size() > 1;
      parts.at<int>(y, x) = has_parts ? part_label[render.part_ids.at<int>(y, x)] : object_label[o];
    }

  std::array<cv::Mat, kMaskLevels> levels;
  levels[kLevelLarge] = whole.clone();
  levels[kLevelMiddle] = parts.clone();
  // s: parts, some split in two (over-segmentation).
  levels[kLevelSmall] = parts.clone();
  {
    std::map<int, int> area;
    for (int k = 0; k < H * W; ++k) {
      const int l = levels[kLevelSmall].ptr<int>()[k];
      if (l >= 0) ++area[l];
    }
    for (const auto& [label, count] : area)
      if (count > 20 * small && u(rng) < faults.over_segment) {
        const int half = new_segment(segments[label].names.begin()->first);
        Split(&levels[kLevelSmall], label, half, rng);
      }
  }
  // default: whole objects, sometimes two touching objects merged (under-segmentation).
  levels[kLevelDefault] = whole.clone();
  if (u(rng) < faults.under_segment) {
    std::vector<std::pair<int, int>> touching;
    for (int y = 0; y + 1 < H; ++y)
      for (int x = 0; x + 1 < W; ++x) {
        const int a = render.object_ids.at<int>(y, x);
        for (const int b :
             {render.object_ids.at<int>(y, x + 1), render.object_ids.at<int>(y + 1, x)})
          if (a >= 0 && b >= 0 && a != b && !layout.objects[a].stuff && !layout.objects[b].stuff)
            touching.emplace_back(std::min(a, b), std::max(a, b));
      }
    std::sort(touching.begin(), touching.end());
    touching.erase(std::unique(touching.begin(), touching.end()), touching.end());
    if (!touching.empty()) {
      const auto [a, b] =
          touching[std::uniform_int_distribution<size_t>(0, touching.size() - 1)(rng)];
      const int merged = static_cast<int>(segments.size());
      segments.push_back(
          Segment{{{layout.objects[a].category, 0.0}, {layout.objects[b].category, 0.0}}});
      for (int k = 0; k < H * W; ++k) {
        const int o = render.object_ids.ptr<int>()[k];
        if (o == a || o == b) levels[kLevelDefault].ptr<int>()[k] = merged;
      }
    }
  }

  // Faults common to all levels, then per-level ids in a random order, features per mask.
  LanguageMasks out;
  std::vector<Eigen::VectorXf> rows;
  const int dim = static_cast<int>(vocabulary.embeddings.cols());
  std::normal_distribution<float> normal(0, 1);
  for (int level = 0; level < kMaskLevels; ++level) {
    cv::Mat labels = JitterBoundaries(levels[level], faults.boundary_jitter, reach, rng);
    std::map<int, int> area;
    for (int k = 0; k < H * W; ++k)
      if (labels.ptr<int>()[k] >= 0) ++area[labels.ptr<int>()[k]];
    std::vector<int> kept;
    for (const auto& [label, count] : area)
      if (!(count < small && u(rng) < faults.miss_small)) kept.push_back(label);
    std::shuffle(kept.begin(), kept.end(), rng);
    std::map<int, int> global;
    out.level_begin[level] = static_cast<int>(rows.size());
    out.level_count[level] = static_cast<int>(kept.size());
    for (int label : kept) {
      global[label] = static_cast<int>(rows.size());
      // Names weighted by their pixels in this mask (a merged mask mixes two names).
      std::map<std::string, double> weights;
      for (int k = 0; k < H * W; ++k) {
        if (labels.ptr<int>()[k] != label) continue;
        const int o = render.object_ids.ptr<int>()[k];
        if (segments[label].names.size() == 1)
          weights[segments[label].names.begin()->first] += 1;
        else if (o >= 0)
          weights[layout.objects[o].category] += 1;
      }
      Eigen::VectorXf f = Eigen::VectorXf::Zero(dim);
      for (const auto& [name, w] : weights)
        f +=
            static_cast<float>(w) *
            vocabulary.embeddings.row(vocabulary.Require(name, "synthetic vocabulary")).transpose();
      f.normalize();
      Eigen::VectorXf noise(dim);
      for (int k = 0; k < dim; ++k) noise[k] = normal(rng);
      f += static_cast<float>(faults.modality_gap) * gap_direction +
           static_cast<float>(faults.feature_noise) * noise.normalized();
      rows.push_back(f.normalized());
    }
    cv::Mat ids(H, W, CV_32S, cv::Scalar(-1));
    for (int k = 0; k < H * W; ++k) {
      const auto it = global.find(labels.ptr<int>()[k]);
      if (it != global.end()) ids.ptr<int>()[k] = it->second;
    }
    out.levels[level] = ids;
  }
  out.features.resize(static_cast<int>(rows.size()), dim);
  for (size_t r = 0; r < rows.size(); ++r)
    out.features.row(static_cast<int>(r)) = rows[r].transpose();
  return out;
}

}  // namespace sg::synthetic
