#pragma once
// Simulated sparse depth from a dense depth map (the dense map stays the ground truth), for tests,
// teacher comparisons and evaluation on RGB-D captures. All samplers are deterministic. VIO-style
// corners come from the project's one corner sampler, data::corner_sparse_depth (train/data/corner_points.h).
#include <cstdint>

#include "engine/tensor.h"

namespace mondi::eval {

// LiDAR-style: n_lines horizontal scan lines evenly spaced over rows [top_fraction·H, H), each
// pixel of a line kept with probability keep (Philox stream "lidar_sparse", counter = pixel index).
Tensor simulate_lidar_sparse(const Tensor& depth, int n_lines = 64, double top_fraction = 0.33, double keep = 0.7,
                             uint64_t seed = 0);

// n_points distinct pixels with depth > 0, uniformly at random (partial Fisher–Yates on the valid
// pixels with Philox stream "uniform_sparse").
Tensor simulate_uniform_sparse(const Tensor& depth, int n_points, uint64_t seed = 0);

}  // namespace mondi::eval
