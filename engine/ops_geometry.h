#pragma once
// Geometry ops (autograd wrappers of kernels/backproject.h, kernels/reproject.h, kernels/grid_sample.h).
// API declared by the lead for the trainer; implemented by helper "geometry" in engine/ops_geometry.cpp
// (additions welcome, please keep these signatures). float64 inputs run the reference kernels.
#include "engine/autograd.h"
#include "kernels/grid_sample.h"

namespace mondi {

// pose vector v [N][6] = (axis-angle r, translation t) -> T [N][4][4] (Rodrigues, spec §2); gradient to v.
Var pose_from_axis_angle(const Var& v);

// Sampling coordinates [N][H][W][2] (pixel units) of the rigid reprojection π(K·T·d·K⁻¹x̄) (spec §3.1).
// depth [N][H][W][1], K [N][3][3] (constant), pose T_{t→τ} [N][4][4]; gradients to depth and pose.
Var reproject_coords(const Var& depth, const Tensor& K, const Var& pose);

// Stereo sampling coordinates (u − fb/d·(W−1)/W, v) (spec §3.2); fb [N] constant; gradient to depth.
Var stereo_coords(const Var& depth, const Tensor& fb);

// Bilinear sampling of image [N][H][W][C] at coords [N][Ho][Wo][2] (pixel units, align-corners
// convention) -> [N][Ho][Wo][C]; gradients to the image and the coordinates.
Var grid_sample(const Var& image, const Var& coords, kernels::Padding padding = kernels::Padding::Border);

// xyz = X·z with X = K⁻¹[u v 1]ᵀ on the integer pixel grid of z [N][h][w][1] -> [N][h][w][3];
// gradient to z.
Var backproject(const Var& z, const Tensor& K);

}  // namespace mondi
