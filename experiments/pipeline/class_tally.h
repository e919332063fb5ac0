// Per-class counts of a labelling against its ground truth, over pixels (the semantic and scannet
// protocols) or points (scannet-3d): the ScanNet benchmark's IoU = |truth c and predicted c| /
// |truth c or predicted c| and recall = |truth c and predicted c| / |truth c|, each averaged over
// the classes present in the truth (mIoU, mAcc). Ignored truth counts nowhere, predictions there
// included.
#pragma once

#include <string>
#include <vector>

namespace sg {

struct ClassScore {
  std::string name;
  // lerf-ovs: mean IoU over frames, share of frames passing; semantic, scannet: IoU, recall
  double iou = 0, accuracy = 0;
  // lerf-ovs: frames the category is labelled in; semantic, scannet: views it is present in;
  // scannet-3d: vertices labelled with it
  int frames = 0;
};

class ClassTally {
 public:
  explicit ClassTally(int classes);
  // `truth` outside [0, classes) is ignored; `predicted` -1 is no prediction (nothing drawn).
  void Add(int truth, int predicted);
  // The classes present in the truth, in class order; `frames` from `present_in` when given (one
  // count per class), else the truth's count.
  std::vector<ClassScore> Scores(const std::vector<std::string>& names,
                                 const std::vector<int>& present_in = {}) const;

 private:
  std::vector<double> intersection_, truth_, predicted_;
};

// mIoU and mAcc of the scores (0 for none).
void MeanScores(const std::vector<ClassScore>& scores, double* miou, double* macc);

}  // namespace sg
