#pragma once
// How far an estimated relative pose T̂ = [R̂ t̂; 0 1] is from the true one T = [R t; 0 1] (both
// T_{t→τ}, 4×4 row-major): the translation error ‖t̂ − t‖, both lengths ‖t̂‖ and ‖t‖ (their ratio is the
// scale PoseNet has learned), and the rotation error angle(R̂ᵀR) = acos((tr(R̂ᵀR) − 1) / 2) in degrees.
// The trainer logs them when the training lists carry true poses but PoseNet supplies the poses.
#include "engine/tensor.h"

namespace mondi::train {

struct PoseError {
  double t_err = 0, t_norm_hat = 0, t_norm = 0, r_err_deg = 0;
};

// T_hat, T: 16 numbers each ([4][4] or [1][4][4]; float32 or float64). Throws std::invalid_argument on
// another size.
PoseError pose_error(const Tensor& T_hat, const Tensor& T);

}  // namespace mondi::train
