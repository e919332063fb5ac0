// OpenGaussian's ScanNet protocol (`eval --protocol scannet-3d`), as its scripts/eval_scannet.py
// computes it: every vertex of the scan's mesh <scene>_vh_clean_2.labels.ply (property `label` =
// NYU40 id) takes a class from the 3D model, and mIoU and mAcc are taken over the vertices for
// three subsets of the ScanNet classes, each with its own argmax over only its classes' text
// embeddings; a vertex whose NYU40 id is not in the subset is ignored, as are the predictions on
// it. OpenGaussian's Gaussians are the mesh vertices themselves (initialised there, never
// densified; those of opacity < 0.1 ignored); a SuperG model's neural Gaussians are not, so here a
// vertex takes the class of its nearest neural Gaussian, x_a + O_k exp(l_a) (view-independent),
// i.e. of that Gaussian's SuperG's language feature, and no vertex is ignored for opacity.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "core/model/superg_set.h"
#include "core/optim/parameter_store.h"
#include "experiments/pipeline/class_tally.h"

namespace sg {

// A class subset by NYU40 ids.
struct ClassSubset {
  std::string name;
  std::vector<int> nyu40;
  std::vector<std::string> Names() const;  // the ScanNet class names (core/io/scannet.h)
};

// OpenGaussian's subsets (scripts/eval_scannet.py, `target_id`): 19 classes = the 20 ScanNet
// classes without otherfurniture (39); 15 = those without picture (11), refrigerator (24), shower
// curtain (28) and bathtub (36); 10 = wall, floor, bed, chair, sofa, table, door, window,
// bookshelf, toilet (1, 2, 4, 5, 6, 7, 8, 9, 10, 33).
const std::vector<ClassSubset>& OpenGaussianSubsets();

// Every neural Gaussian's position (k per anchor, anchor-major), whatever its opacity.
std::vector<Eigen::Vector3f> NeuralGaussianPositions(const ParameterStore& stage1);

// Per query point, the index of the nearest of `points` (ties to the lower index).
std::vector<int> NearestPoints(const std::vector<Eigen::Vector3f>& queries,
                               const std::vector<Eigen::Vector3f>& points);

// Per row of `features`, the row of `classes` of highest cosine (both L2-normalised).
std::vector<int> BestClass(const RowMatrix<float>& features, const RowMatrix<float>& classes);

struct SubsetScore {
  std::string name;
  double miou = 0, macc = 0;
  int vertices = 0;                 // with a class of the subset
  std::vector<ClassScore> classes;  // present ones; frames = their vertices
};
// One subset's scores: `vertex_nyu40` the truth, `predicted` per vertex an index into the subset.
SubsetScore ScoreVertices(const std::vector<int>& vertex_nyu40, const std::vector<int>& predicted,
                          const ClassSubset& subset);

}  // namespace sg
