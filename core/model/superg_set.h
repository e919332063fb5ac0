// Super-Gaussians: the anchors' hard assignment to SuperGs (stage 2), each SuperG's centre and
// segmentation features, and the SuperG graph grouping of the paper's appendix: instances are the
// connected components of the graph linking each SuperG to those of its k nearest (by centre) whose
// instance features have cosine > tau_Ins; within each instance, parts are the components of the
// same graph restricted to the instance with hierarchical features and tau_Hier.
#pragma once

#include <string>
#include <vector>

#include "core/model/anchor_association.h"
#include "core/model/mlp.h"
#include "core/optim/parameter_store.h"

namespace sg {

class Config;

// Per anchor, from a stage-1 model: the mean over its k neural Gaussians of F_I([f^s, x]) and of
// F_H([f^s, x]), each Gaussian weighted by its opacity averaged over the given camera centres
// (slots whose opacity is never positive are never drawn, so their features were never trained),
// L2-normalised. Without viewpoints every slot weighs the same.
struct AnchorSegmentation {
  RowMatrix<float> instance, hierarchical;  // N x |g|, N x |h|
};
AnchorSegmentation DecodeAnchorSegmentation(const ParameterStore& stage1,
                                            const std::vector<Eigen::Vector3d>& viewpoints = {});

struct SuperGSet {
  int num_superg = 0;
  std::vector<int> superg_of_anchor;        // N
  RowMatrix<float> centres;                 // S x 3, mean anchor position
  RowMatrix<float> instance, hierarchical;  // S x D, normalised mean anchor features
  std::vector<int> instance_of_superg;      // S, in 0..num_instances-1
  std::vector<int> part_of_superg;          // S, in 0..num_parts-1 (parts never span instances)
  int num_instances = 0, num_parts = 0;
  // Each anchor's SuperGs for rendering the language map: the clustering's soft association when
  // it has one, else the hard assignment. `soft` says which.
  AnchorAssociation association;
  bool soft = false;

  // Anchors of each SuperG; SuperGs of each instance or part.
  std::vector<std::vector<int>> AnchorsOf() const;
  std::vector<int> InstanceOfAnchor() const;
  std::vector<int> PartOfAnchor() const;
};

// Centres and features from an assignment (every SuperG in 0..num_superg-1 must have an anchor),
// associated hard.
SuperGSet MakeSuperGSet(const std::vector<int>& superg_of_anchor, int num_superg,
                        const RowMatrix<float>& positions, const AnchorSegmentation& features);

struct GroupingOptions {
  int graph_k = 3;        // query.graph_k
  double tau_ins = 0.8;   // query.tau_ins
  double tau_hier = 0.9;  // query.tau_hier
  // query.grouping_linkage: "single" (the paper: connected components of the edges above tau) or
  // "mean" (average linkage over the same kNN graph; see MeanLinkage in the .cc).
  std::string linkage = "single";

  static GroupingOptions FromConfig(const Config& config);  // the query.* keys above
};
void GroupSuperGs(SuperGSet* superg, const GroupingOptions& options);

// Stored in checkpoint 2 as store tensors "superg.of_anchor" (N x 1), "superg.instance" and
// "superg.part" (S x 1), with the anchor features "superg.anchor_instance" and
// "superg.anchor_hierarchical" (N x D) and, when soft, the association "superg.association" and
// "superg.association_weight" (N x k); the rest is recomputed on load. A checkpoint without an
// association reads as hard.
void AddSuperGTensors(const SuperGSet& superg, const AnchorSegmentation& features,
                      ParameterStore* store);
SuperGSet ReadSuperGSet(const ParameterStore& stage2, const ParameterStore& stage1);

}  // namespace sg
