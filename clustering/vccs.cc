#include "clustering/vccs.h"

#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/segmentation/supervoxel_clustering.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <map>
#include <utility>
#include <vector>

#include "clustering/normalised_features.h"
#include "core/spatial/point_index.h"

namespace sg {
namespace {

// The weights of VCCS's voxel distance, as in PCL's supervoxel tutorial.
constexpr float kColorImportance = 0.2f;
constexpr float kSpatialImportance = 0.4f;
constexpr float kNormalImportance = 1.0f;
constexpr float kVoxelPerSeedResolution = 0.5f;
constexpr int kMaxRuns = 12;

using Cloud = pcl::PointCloud<pcl::PointXYZRGBA>;
using NormalCloud = pcl::PointCloud<pcl::Normal>;

// The projection of the (centred) rows of `features` on their first three principal components,
// and each component's standard deviation; zero columns where there are fewer than 3 dimensions.
void PrincipalComponents(const RowMatrixXf& features, Eigen::MatrixX3f* projected,
                         Eigen::Vector3f* stddev) {
  projected->setZero(features.rows(), 3);
  stddev->setZero();
  if (features.cols() == 0) return;
  const Eigen::MatrixXd covariance = features.cast<double>().transpose() * features.cast<double>() /
                                     static_cast<double>(features.rows());
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> solver(covariance);
  const int components = std::min<int>(3, static_cast<int>(features.cols()));
  for (int c = 0; c < components; ++c) {
    const Eigen::Index largest = features.cols() - 1 - c;  // eigenvalues come in increasing order
    projected->col(c) = features * solver.eigenvectors().col(largest).cast<float>();
    (*stddev)[c] = static_cast<float>(std::sqrt(std::max(0.0, solver.eigenvalues()[largest])));
  }
}

void MakeClouds(const AnchorFeatures& anchors, Cloud* cloud, NormalCloud* normals) {
  Eigen::MatrixX3f projected;
  Eigen::Vector3f stddev;
  PrincipalComponents(NormalisedFeatures(anchors, /*with_positions=*/false), &projected, &stddev);
  cloud->resize(static_cast<size_t>(anchors.size()));
  normals->resize(static_cast<size_t>(anchors.size()));
  for (int i = 0; i < anchors.size(); ++i) {
    pcl::PointXYZRGBA& p = (*cloud)[static_cast<size_t>(i)];
    p.getVector3fMap() = anchors.positions.row(i).transpose();
    std::uint8_t rgb[3];
    for (int c = 0; c < 3; ++c) {
      const float z = stddev[c] > 0 ? projected(i, c) / stddev[c] : 0.0f;
      rgb[c] = static_cast<std::uint8_t>(std::lround(std::clamp(128.0f + 64.0f * z, 0.0f, 255.0f)));
    }
    p.r = rgb[0];
    p.g = rgb[1];
    p.b = rgb[2];
    p.a = 255;
    // A zero vector (no features) makes the normal term the same for every pair of voxels.
    (*normals)[static_cast<size_t>(i)].getNormalVector3fMap() =
        projected.row(i).transpose().normalized();
  }
}

// One VCCS run: the supervoxel label of every anchor, 0 for none.
std::vector<std::uint32_t> RunVccs(const Cloud::ConstPtr& cloud,
                                   const NormalCloud::ConstPtr& normals, float seed_resolution,
                                   float min_voxel_resolution) {
  pcl::SupervoxelClustering<pcl::PointXYZRGBA> vccs(
      std::max(kVoxelPerSeedResolution * seed_resolution, min_voxel_resolution), seed_resolution);
  vccs.setUseSingleCameraTransform(false);  // anchors are not a depth image
  vccs.setInputCloud(cloud);
  vccs.setNormalCloud(normals);
  vccs.setColorImportance(kColorImportance);
  vccs.setSpatialImportance(kSpatialImportance);
  vccs.setNormalImportance(kNormalImportance);
  std::map<std::uint32_t, pcl::Supervoxel<pcl::PointXYZRGBA>::Ptr> supervoxels;
  vccs.extract(supervoxels);
  std::vector<std::uint32_t> labels(cloud->size(), 0);
  if (supervoxels.empty()) return labels;
  const pcl::PointCloud<pcl::PointXYZL>::Ptr labelled = vccs.getLabeledCloud();
  for (size_t i = 0; i < labels.size(); ++i) labels[i] = (*labelled)[i].label;
  return labels;
}

// Labels 0 take the label of the nearest labelled anchor; all anchors become one SuperG if none is.
SuperGAssignment FillUnlabelled(const std::vector<Eigen::Vector3f>& positions,
                                const std::vector<std::uint32_t>& labels) {
  std::vector<Eigen::Vector3f> labelled_positions;
  std::vector<int> labelled_label;
  for (size_t i = 0; i < labels.size(); ++i) {
    if (labels[i] == 0) continue;
    labelled_positions.push_back(positions[i]);
    labelled_label.push_back(static_cast<int>(labels[i]));
  }
  std::vector<int> filled(labels.size(), 0);
  if (labelled_positions.empty()) return CompactAssignment(filled);
  const PointIndex index(std::move(labelled_positions));
  std::vector<int> nearest;
  std::vector<float> squared_distance;
  for (size_t i = 0; i < labels.size(); ++i) {
    if (labels[i] != 0) {
      filled[i] = static_cast<int>(labels[i]);
    } else {
      index.KNearest(positions[i], 1, &nearest, &squared_distance);
      filled[i] = labelled_label[static_cast<size_t>(nearest[0])];
    }
  }
  return CompactAssignment(filled);
}

}  // namespace

SuperGAssignment VccsClustering::Cluster(const AnchorFeatures& anchors, int target_superg) {
  CheckClusteringInput(anchors, target_superg, "vccs");
  std::vector<Eigen::Vector3f> positions(static_cast<size_t>(anchors.size()));
  for (int i = 0; i < anchors.size(); ++i)
    positions[static_cast<size_t>(i)] = anchors.positions.row(i).transpose();
  const float extent =
      (anchors.positions.colwise().maxCoeff() - anchors.positions.colwise().minCoeff()).norm();
  if (!(extent > 0)) return CompactAssignment(std::vector<int>(positions.size(), 0));

  Cloud::Ptr cloud(new Cloud);
  NormalCloud::Ptr normals(new NormalCloud);
  MakeClouds(anchors, cloud.get(), normals.get());
  // Voxels no finer than the anchor spacing (or a tiny fraction of the extent with duplicates).
  const float min_voxel =
      std::max(static_cast<float>(MedianNearestNeighbourDistance(positions)), 1e-4f * extent);
  // The count falls as the seed resolution grows: from about one supervoxel per voxel at twice the
  // voxel size to one at the extent.
  float fine = 2 * min_voxel, coarse = extent;
  SuperGAssignment best;
  for (int run = 0; run < kMaxRuns; ++run) {
    const float seed_resolution = std::sqrt(fine * coarse);
    SuperGAssignment result =
        FillUnlabelled(positions, RunVccs(cloud, normals, seed_resolution, min_voxel));
    const int count = result.num_superg;
    if (best.num_superg == 0 ||
        std::abs(count - target_superg) < std::abs(best.num_superg - target_superg))
      best = std::move(result);
    if (count == target_superg) break;
    (count > target_superg ? fine : coarse) = seed_resolution;
  }
  return best;
}

}  // namespace sg
