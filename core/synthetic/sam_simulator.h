// SAM-like multi-level masks and CLIP-like mask features from the true object and part ids, with
// the faults real masks have: jittered boundaries, over-segmented parts, merged neighbours, missed
// small regions, and ids that differ per view. Output in LangSplat's layout (levels default, s,
// m, l). A mask's feature is its name's real CLIP text embedding plus a modality gap and noise.
#pragma once

#include <cstdint>

#include "core/io/langsplat.h"
#include "core/io/text_features.h"
#include "core/synthetic/ray_caster.h"
#include "core/synthetic/scene_layout.h"

namespace sg::synthetic {

struct SamFaults {
  double boundary_jitter = 0.3;  // probability that a boundary pixel takes a neighbour's label
  double over_segment = 0.25;    // probability that an s-level segment is split in two
  double under_segment =
      0.3;                  // probability per view that two touching objects merge (default level)
  double miss_small = 0.5;  // probability that a small segment is missed
  double small_fraction = 0.0015;  // "small": below this fraction of the image
  double modality_gap =
      3.0;  // norm of the shared offset from text features (cosine ~0.3, as CLIP image-text)
  double feature_noise = 0.4;  // norm of the per-mask noise
};

// The direction of the modality gap: a unit vector orthogonal to every vocabulary embedding, so
// that it shifts all similarities alike and leaves their ranking to the noise.
Eigen::VectorXf ModalityGapDirection(const TextFeatures& vocabulary, uint64_t seed);

LanguageMasks SimulateSam(const SceneLayout& layout, const RenderedView& render,
                          const TextFeatures& vocabulary, const Eigen::VectorXf& gap_direction,
                          const SamFaults& faults, uint64_t seed);

}  // namespace sg::synthetic
