#include "experiments/pipeline/class_tally.h"

#include "core/error.h"

namespace sg {

ClassTally::ClassTally(int classes)
    : intersection_(classes, 0), truth_(classes, 0), predicted_(classes, 0) {}

void ClassTally::Add(int truth, int predicted) {
  const int C = static_cast<int>(truth_.size());
  if (truth < 0 || truth >= C) return;
  ++truth_[truth];
  if (predicted >= 0 && predicted < C) ++predicted_[predicted];
  if (predicted == truth) ++intersection_[truth];
}

std::vector<ClassScore> ClassTally::Scores(const std::vector<std::string>& names,
                                           const std::vector<int>& present_in) const {
  if (names.size() != truth_.size() || (!present_in.empty() && present_in.size() != truth_.size()))
    throw Error("ClassTally", "one name (and count) per class expected");
  std::vector<ClassScore> scores;
  for (size_t c = 0; c < truth_.size(); ++c) {
    if (truth_[c] == 0) continue;
    ClassScore s;
    s.name = names[c];
    s.frames = present_in.empty() ? static_cast<int>(truth_[c]) : present_in[c];
    s.iou = intersection_[c] / (truth_[c] + predicted_[c] - intersection_[c]);
    s.accuracy = intersection_[c] / truth_[c];
    scores.push_back(s);
  }
  return scores;
}

void MeanScores(const std::vector<ClassScore>& scores, double* miou, double* macc) {
  *miou = *macc = 0;
  for (const ClassScore& s : scores) {
    *miou += s.iou;
    *macc += s.accuracy;
  }
  if (!scores.empty()) {
    *miou /= static_cast<double>(scores.size());
    *macc /= static_cast<double>(scores.size());
  }
}

}  // namespace sg
