#include "core/mask_hierarchy.h"

#include <algorithm>
#include <map>
#include <numeric>

#include "core/config/config.h"
#include "core/error.h"

namespace sg {
namespace {

// Per-pixel membership bitsets over the input masks, stored as `words` 64-bit words per pixel.
class Membership {
 public:
  Membership(int pixels, int masks) : words_((masks + 63) / 64), bits_(size_t(pixels) * words_) {}
  void Set(int pixel, int mask) { Word(pixel, mask) |= Bit(mask); }
  bool Test(int pixel, int mask) const {
    return bits_[size_t(pixel) * words_ + mask / 64] & Bit(mask);
  }
  const uint64_t* Row(int pixel) const { return &bits_[size_t(pixel) * words_]; }
  int words() const { return words_; }

 private:
  static uint64_t Bit(int mask) { return uint64_t{1} << (mask % 64); }
  uint64_t& Word(int pixel, int mask) { return bits_[size_t(pixel) * words_ + mask / 64]; }
  int words_;
  std::vector<uint64_t> bits_;
};

}  // namespace

MaskHierarchy BuildMaskHierarchy(const std::vector<cv::Mat>& masks,
                                 const MaskHierarchyOptions& options) {
  MaskHierarchy out;
  if (masks.empty()) throw Error("mask hierarchy", "no masks given");
  const int rows = masks[0].rows, cols = masks[0].cols, n = static_cast<int>(masks.size());
  const int pixels = rows * cols;
  for (const cv::Mat& m : masks)
    if (m.rows != rows || m.cols != cols || m.type() != CV_8U)
      throw Error("mask hierarchy", "masks must be CV_8U and all of one size");

  // Rank masks by area (ties by input order) and record each mask's pixels.
  std::vector<std::vector<int>> pixels_of(n);
  for (int i = 0; i < n; ++i) {
    const uint8_t* p = masks[i].ptr<uint8_t>();
    for (int k = 0; k < pixels; ++k)
      if (p[k]) pixels_of[i].push_back(k);
  }
  std::vector<int> order(n);
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(),
                   [&](int a, int b) { return pixels_of[a].size() < pixels_of[b].size(); });
  std::vector<int> rank(n);
  for (int r = 0; r < n; ++r) rank[order[r]] = r;

  // Bits are indexed by rank, so "larger masks" are the higher bits.
  Membership member(pixels, n);
  for (int i = 0; i < n; ++i)
    for (int k : pixels_of[i]) member.Set(k, rank[i]);

  std::vector<bool> nested(n, false);
  std::vector<int> overlap(n);
  for (int r = 0; r < n; ++r) {
    const std::vector<int>& own = pixels_of[order[r]];
    if (own.empty()) continue;
    std::fill(overlap.begin(), overlap.end(), 0);
    for (int k : own) {
      const uint64_t* row = member.Row(k);
      for (int w = r / 64; w < member.words(); ++w) {
        uint64_t bits = row[w];
        while (bits) {
          const int b = w * 64 + __builtin_ctzll(bits);
          bits &= bits - 1;
          if (b > r) ++overlap[b];
        }
      }
    }
    for (int s = r + 1; s < n; ++s) {
      if (overlap[s] > options.containment * own.size()) {
        nested[r] = true;
        std::vector<int>& larger = pixels_of[order[s]];
        for (int k : own) {
          if (!member.Test(k, s)) {
            member.Set(k, s);
            larger.push_back(k);
          }
        }
      }
    }
  }

  // Instances: masks nested in no other; paint from large to small so the smaller wins overlaps.
  out.instance_ids = cv::Mat(rows, cols, CV_32S, cv::Scalar(-1));
  int* inst = out.instance_ids.ptr<int>();
  for (int r = n - 1; r >= 0; --r) {
    if (nested[r] || pixels_of[order[r]].empty()) continue;
    const int id = out.num_instances++;
    out.instance_source.push_back(order[r]);
    for (int k : pixels_of[order[r]]) inst[k] = id;
  }

  // Patches: distinct non-empty membership signatures with enough pixels.
  std::map<std::vector<uint64_t>, std::vector<int>> groups;
  for (int k = 0; k < pixels; ++k) {
    const uint64_t* row = member.Row(k);
    if (std::all_of(row, row + member.words(), [](uint64_t w) { return w == 0; })) continue;
    groups[std::vector<uint64_t>(row, row + member.words())].push_back(k);
  }
  out.patch_ids = cv::Mat(rows, cols, CV_32S, cv::Scalar(-1));
  int* patch = out.patch_ids.ptr<int>();
  std::vector<std::vector<uint64_t>> signatures;
  for (const auto& [signature, members] : groups) {
    if (static_cast<int>(members.size()) < options.min_patch_pixels) continue;
    const int id = out.num_patches++;
    signatures.push_back(signature);
    out.patch_pixels.push_back(static_cast<int>(members.size()));
    // Every pixel of a patch has the same signature, hence the same instance (by the painting).
    out.patch_instance.push_back(inst[members.front()]);
    for (int k : members) patch[k] = id;
  }
  out.correlation.resize(out.num_patches, out.num_patches);
  for (int p = 0; p < out.num_patches; ++p)
    for (int q = p; q < out.num_patches; ++q) {
      int shared = 0;
      for (size_t w = 0; w < signatures[p].size(); ++w)
        shared += __builtin_popcountll(signatures[p][w] & signatures[q][w]);
      out.correlation(p, q) = out.correlation(q, p) = shared;
    }
  return out;
}

std::vector<cv::Mat> MasksFromLevels(const LanguageMasks& masks) {
  const int total = static_cast<int>(masks.features.rows());
  std::vector<cv::Mat> out(total);
  for (cv::Mat& m : out) m = cv::Mat::zeros(masks.height(), masks.width(), CV_8U);
  for (const cv::Mat& level : masks.levels) {
    const int* ids = level.ptr<int>();
    for (int k = 0; k < level.rows * level.cols; ++k)
      if (ids[k] >= 0 && ids[k] < total) out[ids[k]].data[k] = 1;
  }
  return out;
}

MaskHierarchyOptions MaskHierarchyOptions::FromConfig(const Config& config) {
  MaskHierarchyOptions o;
  o.containment = config.GetDouble("stage1.mask_merge_coverage");
  o.min_patch_pixels = static_cast<int>(config.GetInt("stage1.hier_min_patch_pixels"));
  return o;
}

}  // namespace sg
