// Scenes without seed points (NeRF-synthetic ones have no COLMAP points) start from random points
// in 3DGS's cube [-1.3, 1.3]^3, which holds the objects of those scenes.
#pragma once

namespace sg {

constexpr float kRandomInitHalfExtent = 1.3f;

}  // namespace sg
