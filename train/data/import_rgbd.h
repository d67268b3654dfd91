#pragma once
// Converts RGB-D sequences into the VOID layout (docs/reference-behaviour.md §VOID layout) with simulated VIO-like sparse
// depth (corner_points.h) and the dense depth as ground truth. Input layouts:
//   tum    rgb.txt, depth.txt ("timestamp path" lines, '#' comments), optional groundtruth.txt
//          ("timestamp tx ty tz qx qy qz qw", camera-to-world); depth scale 5000; rgb/depth associated by
//          nearest timestamp within max_time_diff, poses likewise
//   sun3d  frame-N.color.png, frame-N.depth.png (mm, scale 1000), frame-N.pose.txt (4x4 camera-to-world),
//          camera-intrinsics.txt (3x3)   [3DMatch / SUN3D]
//   plain  N.png (or N.ppm) and N_depth.png (or N_depth.pgm), intrinsics from flags or camera-intrinsics.txt
// Output (paths in lists are relative to `output`, so use it as the dataset root):
//   data/<seq>/image/<name>.png          triplet [t-δ | t | t+δ] for frames whose neighbours id±δ exist
//   data/<seq>/image_single/<name>.png   single frames (see `singles`)
//   data/<seq>/{sparse_depth,validity_map,ground_truth}/<name>.png, data/<seq>/pose/<name>.txt
//   data/<seq>/{sparse_depth,validity_map}_<k>/<name>.png          nested subsets (see nested_points)
//   data/<seq>/K.npy, data/<seq>/K.txt
//   train_{image,sparse_depth,validity_map,ground_truth,intrinsics[,pose]}.txt   (triplets)
//   test_{image,sparse_depth,validity_map,ground_truth,intrinsics}.txt           (single frames)
//   {train,test}_{sparse_depth,validity_map}_<k>.txt                                 (nested subsets)
// Relative poses T_{t->τ} = inv(T_τ) · T_t from the camera-to-world poses (X_τ = T_{t->τ} X_t).
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "train/data/corner_points.h"
#include "train/data/formats.h"

namespace mondi::data {

struct ImportOptions {
  std::string input, output;
  std::string format = "auto";  // auto | tum | sun3d | plain
  std::string sequence;         // default: the input folder's name
  int delta = 1;                // neighbour distance in frames for triplets
  int n_points = 0;             // sparse points per frame; 0 = round(density · H · W)
  double density = 0.005;
  // Smaller point counts written beside the main sparse depth, each the first k points of the same
  // ranking (corner_point_order), so each is a subset of every larger one: sparse_depth_<k>/ and
  // {train,test}_{sparse_depth,validity_map}_<k>.txt. For teachers computed from fewer points than the
  // student sees (docs/teachers.md).
  std::vector<int> nested_points;
  CornerOptions corners;        // the sampler's variant and depth cap (n_points is set per frame)
  double depth_scale = 0;       // raw value / scale = metres; 0 = the layout's default
  std::optional<Mat3> K;        // overrides camera-intrinsics.txt
  double max_time_diff = 0.02;  // s, TUM associations
  // Which frames also become single-frame (test) samples: all of them (default; the test lists then
  // share frames with the training triplets' centres), unpaired (only frames without a triplet: a
  // disjoint split) or none.
  std::string singles = "all";
};

struct RgbdFrame {
  int64_t id = 0;  // frame number (sun3d, plain) or association index (tum)
  std::string name, color, depth;
  bool has_pose = false;
  Mat4 camera_to_world{};
};

struct RgbdSequence {
  std::string format;
  std::vector<RgbdFrame> frames;  // sorted by id
  Mat3 K{};
  double depth_scale = 0;
};

// Scans `options.input` (no image decoding). Errors name the folder or file.
RgbdSequence scan_rgbd_folder(const ImportOptions& options);

struct ImportResult {
  RgbdSequence sequence;
  int64_t n_triplets = 0, n_singles = 0, n_points_total = 0;
  bool wrote_poses = false;          // train_pose.txt, written only when every triplet has a pose
  int64_t n_triplets_posed = 0;      // triplets whose three frames all have a pose
  std::vector<std::string> lists;  // list files written
  int64_t n_frames_without_points = 0;
  double median_depth = 0;             // median over frames of each frame's median valid depth (m)
  std::vector<std::string> warnings;   // implausible depth unit, frames without points
};

ImportResult import_rgbd(const ImportOptions& options);

}  // namespace mondi::data
