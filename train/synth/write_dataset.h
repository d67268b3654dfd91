#pragma once
// The synthetic datasets (`mondi synth`): VOID-like indoor sequences or KITTI-like street drives
// written in the reference layouts (docs/reference-behaviour.md §VOID layout, §KITTI layout), with the true relative poses as an extra.
//
// Output under <root> = output_path; every list line is relative to <root> (as the reference's lists are
// relative to its repository root), so the dataset can be moved; commands find <root> from a list's
// folder (train/data/path_list.h).
// VOID mode (d = each requested point count):
//   data/void_synth/data/<split>_room_<j>/image/<f>.png          train: [t-δ | t | t+δ] (W·3 wide), val/test: frame t
//   data/void_synth/data/<split>_room_<j>/ground_truth/<f>.png   16-bit, metres·256
//   data/void_synth/data/<split>_room_<j>/pose/<f>.txt           train only, see below
//   data/void_synth/data/<split>_room_<j>/K.npy, K.txt           3×3 intrinsics
//   data/void_synth/void_<d>/data/<split>_room_<j>/{sparse_depth,validity_map}/<f>.png
//   training/void/void_train_{image,sparse_depth,validity_map,ground_truth,intrinsics,pose}_<d>.txt
//   validation/void/void_val_{image,sparse_depth,validity_map,ground_truth,intrinsics}_<d>.txt
//   testing/void/void_test_{image,sparse_depth,validity_map,ground_truth,intrinsics}_<d>.txt
// KITTI mode (s = left/right, c = 02/03):
//   data/kitti_synth/<split>/<drive>/image_<c>/<f>.png           train: triplets, val/test: left frame t
//   data/kitti_synth/<split>/<drive>/proj_depth/{velodyne_raw,groundtruth}/image_<c>/<f>.png
//   data/kitti_synth/<split>/<drive>/pose/image_<c>/<f>.txt
//   data/kitti_synth/<split>/<drive>/{intrinsics,focal_length_baseline}_<s>.npy   ([f, B] with B = baseline)
//   training/kitti/kitti_train[_nonstatic]_{images,sparse_depth,ground_truth,focal_length_baseline,intrinsics,pose}_<s>.txt
//   validation/kitti/kitti_val_{image,sparse_depth,ground_truth,intrinsics}.txt
//   testing/kitti/kitti_test_{image,sparse_depth,ground_truth,intrinsics}.txt
// Pose files: 8 lines of 4 numbers = two 4×4 row-major matrices, T_{t→t−δ} then T_{t→t+δ}; each maps a
// 3-D point of camera t (metres) into camera t−δ / t+δ: X_τ = R X_t + t.
// Validity maps: 16-bit {0, 256}. Optional previews: preview/<split>_<i>.png = image t | colour-mapped
// depth (turbo, near = red, 0–8 m / 0–80 m) | sparse points on the darkened image. Sample i of a split is sequence i / samples_per_sequence, position
// i % samples_per_sequence, and does not depend on the split's size or on the thread count.
#include <cstdint>
#include <string>
#include <vector>

#include "train/synth/render.h"
#include "train/synth/sparse_points.h"

namespace mondi::synth {

enum class SynthMode { Void, Kitti };
enum class Split { Train = 0, Val = 1, Test = 2 };
const char* split_name(Split s);

struct SynthOptions {
  std::string output_path;
  uint64_t seed = 0;
  SynthMode mode = SynthMode::Void;
  int n_train = 100, n_val = 20, n_test = 20;
  int height = 0, width = 0;   // 0: mode default (VOID 240×320, KITTI 192×640)
  std::vector<int> n_points;   // VOID point counts per image; empty: round(0.005·H·W)
  int samples_per_sequence = 20;
  bool antialias = true;
  double sparse_noise = 0.0;   // VOID: relative depth noise of the sparse points
  double baseline = 0.54;      // KITTI stereo baseline (metres)
  LidarConfig lidar;
  bool progress = true;        // progress and ETA on stderr
  int preview = 0;             // write preview/<split>_<i>.png (image | depth | sparse) for the first samples
};

// Fills the mode defaults and checks the values (std::invalid_argument naming the flag).
SynthOptions resolve(const SynthOptions& options);
Intrinsics synth_intrinsics(SynthMode mode, int height, int width);

struct VoidSample {
  Frame frames[3];  // t−δ, t, t+δ (val/test: only frames[1])
  Intrinsics K;
  Rigid to_prev, to_next;  // T_{t→t−δ}, T_{t→t+δ}
  std::vector<std::vector<float>> sparse;  // one [H][W] map per options.n_points entry
  std::string sequence, frame;
};

struct KittiSample {
  Frame left[3], right[3];  // val/test: only left[1]
  Intrinsics K;
  double baseline = 0;
  Rigid left_to_prev, left_to_next, right_to_prev, right_to_next;
  std::vector<float> sparse_left, sparse_right;
  std::string drive, frame;
};

// `options` must be resolved.
VoidSample make_void_sample(const SynthOptions& options, Split split, int index);
KittiSample make_kitti_sample(const SynthOptions& options, Split split, int index);

// Renders and writes the whole dataset; samples run in parallel (OpenMP).
void write_synth_dataset(const SynthOptions& options);

}  // namespace mondi::synth
