// The prototype contrast shared by L_Ins (paper eq. 1) and L_Hier (paper appendix, OmniSeg3D).
//
// Pixels belong to groups (instance masks, or part patches). Features are L2-normalised per pixel
// (f / sqrt(|f|² + 1e-12)); group q has the prototype u_q = mean of its pixels' features and the
// OmniSeg3D temperature tau_q = clip(10 sum_t |f_t - u_q| / (n_q log(n_q + 10)), min, max), held
// constant in the derivative (detached, as OmniSeg3D and PCL do). For a pixel t of group p,
//   L^t(r) = -log( exp(f_t . u_r / tau_r) / sum_q exp(f_t . u_q / tau_q) ),
// and with the levels R_1, R_2, ... of p (R_1 holds p itself),
//   l_t = sum_d w^(d-1) / |R_d| sum_{r in R_d} max(L^t(r), max_{r' in R_{d-1}} L^t(r')),
// where the max is absent at d = 1 and w = 1 / level_weight_base. With the single level {p} this is
// eq. 1's pixel term. The loss averages l_t over the pixels of each group, then over the groups:
// eq. 1 sums pixels, which would tie the scale of lambda_Ins to the image size.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "core/pixel_sample.h"

namespace sg {

struct ContrastiveGroups {
  const int32_t* group_of_pixel = nullptr;  // per pixel: group in [0, num_groups), or -1
  int num_groups = 0;
  // levels[p][d]: the groups at level d + 1 of group p; levels[p][0] must contain p.
  std::vector<std::vector<std::vector<int>>> levels;
  double level_weight_base = 5.0;  // level d weighs base^-(d-1)
  double temperature_min = 0.5, temperature_max = 1.0;
  // The pixels that take part; the prototypes, temperatures and averages are over them: an
  // unbiased, cheaper estimate at high resolution, where the loss's cost grows with pixels x
  // groups.
  PixelSample sample;
};

// Levels for the instance loss: each group alone.
std::vector<std::vector<std::vector<int>>> SingleLevels(int num_groups);
// Levels for the hierarchical loss from the patch correlation (number of masks two patches
// share): for patch p, the distinct positive correlations in decreasing order, each one level.
std::vector<std::vector<std::vector<int>>> CorrelationLevels(const Eigen::MatrixXi& correlation);

// features: D x pixels, planar. Returns the loss; when `gradient` is non-null, adds weight * dL/d
// features to it (same layout). Groups without pixels are left out. Bit-identical whatever the
// number of threads (fixed pixel chunks reduced in order).
template <typename S>
double ContrastiveLoss(const S* features, int dim, int pixels, const ContrastiveGroups& groups,
                       double weight, S* gradient);

}  // namespace sg
