#pragma once
// Reconstructing I_t from other views with the student's depth (docs/reference-behaviour.md §Reconstruction):
//   temporal: Î_τ(x) = I_τ(π(K·T_{t→τ}·d̂(x)·K⁻¹x̄))    (bilinear, border padding)
//   stereo:   Î_s(x) = I_s(u − f·B/d̂(x)·(W−1)/W, v)
// Gradients flow into d̂ and, for a PoseNet pose, into the pose vector.
#include "engine/autograd.h"

namespace mondi::train {

// `pose` is T_{t→τ} [N][4][4] (from PoseNet via pose_from_axis_angle, or a constant given pose).
Var reconstruct_temporal(const Var& depth, const Tensor& source_image, const Tensor& K, const Var& pose);
Var reconstruct_stereo(const Var& depth, const Tensor& stereo_image, const Tensor& focal_baseline /* [N][2] */);

}  // namespace mondi::train
