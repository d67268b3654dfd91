#pragma once
// Camera-coordinate maps of the KB layers (docs/reference-behaviour.md §Intrinsics):
//   K_l = K ⊙ [[sx, 1, sx], [1, sy, sy], [1, 1, 1]]   (fx, cx scaled by sx; fy, cy by sy)
//   X(u, v) = K_l⁻¹ · [u, v, 1]ᵀ,  u ∈ [0, w), v ∈ [0, h) integer pixel indices (no half-pixel offset).
// The maps depend on the intrinsics only (data), so they are constants of the graph.
#include "engine/tensor.h"

namespace mondi::model {

// K [N][3][3] -> X [N][h][w][3] of dtype `dt`. K_l is formed in float32 (as the reference does) and
// inverted in double per sample; throws std::invalid_argument when K_l is singular.
Tensor camera_coordinates(const Tensor& K, int64_t h, int64_t w, double sx, double sy, DType dt);

}  // namespace mondi::model
