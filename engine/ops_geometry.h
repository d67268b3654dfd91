#pragma once
// Geometry ops (autograd wrappers of kernels/backproject.h, kernels/reproject.h, kernels/grid_sample.h).
// API declared by the lead for the trainer; implemented by helper "geometry" in engine/ops_geometry.cpp
// (additions welcome, please keep these signatures). float64 inputs run the reference kernels.
#include "engine/autograd.h"
#include "kernels/grid_sample.h"

namespace mondi {

// pose vector v [N][6] = (axis-angle r, translation t) -> T [N][4][4] (Rodrigues, docs/reference-behaviour.md §PoseNet); gradient to v.
Var pose_from_axis_angle(const Var& v);

// Sampling coordinates [N][H][W][2] (pixel units) of the rigid reprojection π(K·T·d·K⁻¹x̄) (docs/reference-behaviour.md §Reconstruction).
// depth [N][H][W][1], K [N][3][3] (constant), pose T_{t→τ} [N][4][4]; gradients to depth and pose.
Var reproject_coords(const Var& depth, const Tensor& K, const Var& pose);

// Stereo sampling coordinates (u − fb/d·(W−1)/W, v) (docs/reference-behaviour.md §Reconstruction); fb [N] constant; gradient to depth.
Var stereo_coords(const Var& depth, const Tensor& fb);

// Bilinear sampling of image [N][H][W][C] at coords [N][Ho][Wo][2] (pixel units, align-corners
// convention) -> [N][Ho][Wo][C]; gradients to the image and the coordinates.
Var grid_sample(const Var& image, const Var& coords, kernels::Padding padding = kernels::Padding::Border);

// xyz = X·z with X = K⁻¹[u v 1]ᵀ on the integer pixel grid of z [N][h][w][1] -> [N][h][w][3];
// gradient to z.
Var backproject(const Var& z, const Tensor& K);

// --- additions by helper "geometry" (no autograd: constants of the graph) ---

// Validity of sampling coordinates [N][Ho][Wo][2] for an H×W source: 1 where 0 ≤ x ≤ W−1 and
// 0 ≤ y ≤ H−1, else 0; [N][Ho][Wo][1], dtype of coords.
Tensor sample_validity(const Tensor& coords, int H, int W);

// Camera-coordinate map X = K⁻¹[u v 1]ᵀ [N][h][w][3] (integer pixel grid, true per-sample inverse).
Tensor camera_coords(const Tensor& K, int N, int h, int w);

// K [N][3][3] scaled for feature level `level` of size h_l×w_l cut from an H×W input (h_1×w_1 = level 1):
// (w_l/W, h_l/H) by default; reference_bug = true reproduces the reference (levels ≥ 1 all use the
// level-1 scale, docs/reference-behaviour.md §Intrinsics).
Tensor intrinsics_for_level(const Tensor& K, int level, int H, int W, int h_l, int w_l, int h_1, int w_1,
                            bool reference_bug = false);

}  // namespace mondi
