#pragma once
// Sparse depth patterns of the synthetic data.
// * VIO-like (VOID): the n points of frame t a visual-inertial tracker would keep — local maxima of
//   the Shi–Tomasi corner score λ_min of the 5×5 structure tensor of the grey image, taken greedily in
//   (randomly perturbed) score order at least 2 px apart, topped up with random pixels (favouring
//   high gradients, 1 px apart while possible) when the view has too few corners. Depth = ground-truth z (optionally × (1 + σ·N(0,1))).
// * LiDAR-like (KITTI): a 64-line scanner rigidly mounted 8 cm above and 27 cm behind the camera;
//   every beam is ray cast into the scene and the hit projected into a camera (nearest z per pixel).
#include <vector>

#include "engine/rng.h"
#include "train/synth/render.h"

namespace mondi::synth {

// [H][W] map with exactly min(n_points, #pixels with depth) non-zero entries.
std::vector<float> vio_sparse_depth(const Frame& frame, int n_points, const Rng& rng, double noise_rel = 0.0);

struct LidarConfig {
  int lines = 64;
  double elevation_top_deg = 2.0, elevation_bottom_deg = -24.8;  // HDL-64E-like vertical field of view
  Vec3 offset_in_camera{0.0, -0.08, -0.27};                      // camera frame (y down, z forward)
  double density = 0.05;  // target fraction of image pixels with a point
  double max_depth = 80.0;
};

// World points hit by `n_azimuth` beams per line spread over ±half_fov (radians) around the
// camera's forward direction.
std::vector<Vec3> lidar_scan(const Scene& scene, const Rigid& camera_to_world, const LidarConfig& config,
                             int n_azimuth, double half_fov);
// Nearest z per pixel of the points that project inside `view` with 0 < z ≤ max_depth.
std::vector<float> project_points(const std::vector<Vec3>& world_points, const View& view, double max_depth);
// The scan of `view`'s LiDAR with the azimuth resolution chosen (two passes) so that about
// config.density of the pixels of `view` receive a point; returns the world points.
std::vector<Vec3> lidar_scan_for_density(const Scene& scene, const View& view, const LidarConfig& config);

}  // namespace mondi::synth
