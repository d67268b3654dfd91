#pragma once
// Simulated sparse depth from a dense depth map (the dense map stays the ground truth), for tests,
// teacher comparisons and evaluation on RGB-D captures. All samplers are deterministic.
#include <cstdint>

#include "engine/tensor.h"

namespace mondi::eval {

// VIO-style: the depth at up to n_points image corners. Corners are local maxima (3×3) of the
// Shi–Tomasi response λ_min of the 5×5-summed structure tensor of the grey image (0.299 R +
// 0.587 G + 0.114 B, central-difference gradients), taken greedily by decreasing response (ties:
// lower pixel index) at least min_distance px apart, only where depth > 0. image [H][W][3] 0..255,
// depth [H][W] metres. Returns [H][W] with the depth at the chosen pixels and 0 elsewhere.
Tensor simulate_corner_sparse(const Tensor& image, const Tensor& depth, int n_points, int min_distance = 5);

// LiDAR-style: n_lines horizontal scan lines evenly spaced over rows [top_fraction·H, H), each
// pixel of a line kept with probability keep (Philox stream "lidar_sparse", counter = pixel index).
Tensor simulate_lidar_sparse(const Tensor& depth, int n_lines = 64, double top_fraction = 0.33, double keep = 0.7,
                             uint64_t seed = 0);

// n_points distinct pixels with depth > 0, uniformly at random (partial Fisher–Yates on the valid
// pixels with Philox stream "uniform_sparse").
Tensor simulate_uniform_sparse(const Tensor& depth, int n_points, uint64_t seed = 0);

}  // namespace mondi::eval
