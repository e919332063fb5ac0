// ScanNet's files as its tools export a scan: SensReader's reader.py writes color/<i>.jpg,
// depth/<i>.png (uint16 millimetres), pose/<i>.txt (4x4 camera-to-world, OpenCV axes; all -inf
// where tracking was lost) and intrinsic/intrinsic_color.txt (4x4 holding fx, fy, cx, cy);
// <scene>_2d-label-filt.zip holds label-filt/<i>.png (uint16 raw ScanNet label ids), which
// scannetv2-labels.combined.tsv maps to NYU40 ids; <scene>_vh_clean_2.ply is the mesh and
// <scene>_vh_clean_2.labels.ply the same vertices with their NYU40 id (property `label`).
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <filesystem>
#include <map>
#include <opencv2/core.hpp>
#include <set>
#include <string>
#include <vector>

#include "core/io/text_features.h"

namespace sg {

// The ScanNet benchmark's 20 classes in its order (its evaluation scripts' CLASS_LABELS and
// VALID_CLASS_IDS), and their NYU40 ids.
constexpr int kScanNetClasses = 20;
const std::array<std::string, kScanNetClasses>& ScanNetClassNames();
const std::array<int, kScanNetClasses>& ScanNetNyu40Ids();
int ScanNetClassOfNyu40(int nyu40);  // index into the 20, or -1
// The row of a ScanNet class name in text features: the name, else its NYU40 spelling
// ("showercurtain", as OpenGaussian's text_features.json has it); an error naming it when absent.
int ScanNetTextRow(const TextFeatures& texts, const std::string& name, const std::string& where);

// A 4x4 matrix as ScanNet writes poses and intrinsics: 4 lines of 4 numbers. Another shape or a
// token that is not a number is an error naming the file; -inf and nan are read as they are.
Eigen::Matrix4d ReadScanNetMatrix(const std::filesystem::path& path);
void WriteScanNetMatrix(const std::filesystem::path& path, const Eigen::Matrix4d& m);

// ScanNet marks a frame without a pose by non-finite entries.
bool IsFinitePose(const Eigen::Matrix4d& camera_to_world);

// fx, fy, cx, cy of intrinsic_color.txt, in ScanNet's (OpenCV's) pixel convention, pixel centres
// at integers. Non-finite values and non-positive focal lengths are errors naming the file.
struct ScanNetIntrinsics {
  double fx = 0, fy = 0, cx = 0, cy = 0;
};
ScanNetIntrinsics ReadScanNetIntrinsics(const std::filesystem::path& path);

// scannetv2-labels.combined.tsv: raw label id (column `id`) -> NYU40 id (column `nyu40id`; an empty
// cell is 0, no NYU40 class). The other columns are not read.
std::map<int, int> ReadScanNetLabelTsv(const std::filesystem::path& path);
struct ScanNetLabelRow {
  int id = 0;
  std::string raw_category;
  int nyu40 = 0;
  std::string nyu40_class;
};
// The tsv's header and the columns above (id, raw_category, category, count, nyu40id, nyu40class).
void WriteScanNetLabelTsv(const std::filesystem::path& path,
                          const std::vector<ScanNetLabelRow>& rows);

// The raw ids of no tsv row met while mapping label images, and their pixels.
struct UnmappedLabels {
  std::set<int> ids;
  int64_t pixels = 0;
};
// CV_32S raw ids -> CV_32S indices into the 20 classes, `ignore` elsewhere: id 0 (unannotated),
// ids whose NYU40 class is not one of the 20, and ids absent from the tsv (added to `unmapped`).
cv::Mat MapScanNetLabels(const cv::Mat& raw, const std::map<int, int>& nyu40_of_raw, int ignore,
                         UnmappedLabels* unmapped);

// depth/<i>.png, uint16 millimetres -> CV_32F metres (0 where the sensor has none), at the depth
// camera's own size.
cv::Mat ReadScanNetDepth(const std::filesystem::path& path);
void WriteScanNetDepth(const std::filesystem::path& path, const cv::Mat& metres);

// The vertices of <scene>_vh_clean_2.ply (x y z, red green blue) and, in its .labels.ply, `label`.
struct ScanNetMesh {
  std::vector<Eigen::Vector3f> points;
  std::vector<Eigen::Vector3f> colors;  // [0, 1]
  std::vector<int> labels;              // NYU40 ids; empty when the file has no `label`
};
ScanNetMesh ReadScanNetMesh(const std::filesystem::path& path);
// Binary little-endian as ScanNet's: float x y z, uchar red green blue alpha, ushort label when
// `labels` is non-empty.
void WriteScanNetMesh(const std::filesystem::path& path, const ScanNetMesh& mesh);

}  // namespace sg
