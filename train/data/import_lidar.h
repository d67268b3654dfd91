#pragma once
// Converts KITTI Velodyne scans with their calibration into the KITTI depth-completion layout
// (docs/import-lidar.md, docs/reference-behaviour.md §Files). Input layouts:
//   raw     <date>/calib_cam_to_cam.txt, <date>/calib_velo_to_cam.txt (and <date>/calib_imu_to_velo.txt for
//           accumulation), <date>/<drive>_sync/velodyne_points/data/N.bin, .../image_0c/data/N.png,
//           .../oxts/data/N.txt; `input` is the date folder or one <drive>_sync folder in it
//   object  velodyne/N.bin, image_<c>/N.png, calib/N.txt (P0..P3, R0_rect, Tr_velo_to_cam); no poses
// A .bin holds float32 little-endian (x, y, z, reflectance) per point, in Velodyne coordinates (metres).
// Output under `output` (list entries are relative to it: it is the dataset root), c = 02 or 03:
//   <seq>/image_c/<N>.png                           the camera image, copied byte for byte
//   <seq>/proj_depth/velodyne_raw/image_c/<N>.png   the scan's sparse depth (16-bit, floor(metres·256))
//   <seq>/proj_depth/groundtruth/image_c/<N>.png    with ground_truth = accumulate or holdout
//   <seq>/intrinsics/image_c.npy (raw: one per drive) | <seq>/intrinsics/image_c/<N>.npy (object)
//   <prefix>_image.txt, <prefix>_sparse_depth.txt, <prefix>_intrinsics.txt [, <prefix>_ground_truth.txt]
// <seq> is the drive folder's name (raw) or `sequence` / the input folder's name (object).
// Projection (kitti_calibration.h): [u', v', w] = P_rect_0c · R_rect_00 · [R|T]_velo_to_cam · X; the point
// falls in pixel (floor(u'/w + 0.5), floor(v'/w + 0.5)) with depth w; points with w outside
// [min_depth, max_depth] or outside the image are dropped, and a pixel keeps its nearest point.
#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include "engine/tensor.h"
#include "train/data/formats.h"
#include "train/data/kitti_calibration.h"

namespace mondi::data {

struct LidarImportOptions {
  std::string input, output;
  std::string layout = "auto";        // auto | raw | object
  std::string drive;                  // raw: only this <drive>_sync folder (default: every one)
  std::string sequence;               // object: output folder name (default: the input folder's name)
  std::string list_prefix = "kitti";
  int camera = 2;                     // 2 (left colour) or 3 (right colour)
  double min_depth = 0.1, max_depth = 100;   // metres, bounds on a projected point's depth w
  std::string ground_truth = "none";  // none | accumulate | holdout
  int accumulate = 5;                 // accumulate: scans id-N .. id+N
  int occlusion_radius = 2;           // accumulate: (2r+1)x(2r+1) pixel window
  double occlusion_margin = 0.1;      // accumulate: drop d when the window holds d' < (1 - margin) d
  double holdout_fraction = 0.1;      // holdout: probability that a projected point goes to ground truth
  uint64_t seed = 1;                  // holdout: Rng(seed, stream_id("lidar_holdout", crc32(sequence) << 32 ^ N)), counter = point index
};

struct LidarImportResult {
  std::string layout;  // raw | object
  int64_t n_frames = 0, n_sequences = 0, n_sparse_points = 0, n_ground_truth_points = 0;
  int64_t n_frames_without_points = 0;  // sparse maps with no point (mondi train refuses such samples)
  std::vector<std::string> lists;  // list files written
};

// Errors name the file (std::runtime_error, "import-lidar: <file>...") or, for an option that is out of
// range or does not fit the layout, the flag (OptionError, which the command reports with exit code 2).
struct OptionError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

LidarImportResult import_lidar(const LidarImportOptions& options);

struct LidarPoint {
  float x, y, z, reflectance;
};

// At most 64 MiB (4 Mi points). Throws FormatError naming the file when its size is not a multiple of
// 16 bytes or a coordinate is not finite (reflectance is not used and not checked).
std::vector<LidarPoint> read_velodyne_bin(const std::string& path);

// A z-buffer: depth[p] > 0 is the nearest point that fell in pixel p (row-major), source[p] the index of
// that point (index_offset + its position in the scan), -1 where depth is 0.
struct ProjectedDepth {
  int64_t H = 0, W = 0;
  std::vector<float> depth;
  std::vector<int64_t> source;
  ProjectedDepth(int64_t h, int64_t w) : H(h), W(w), depth(std::size_t(h * w), 0.f), source(std::size_t(h * w), -1) {}
  int64_t count() const;
  Tensor tensor() const;  // [H][W] metres
};

// Projects X' = M · [x y z 1] (M = velo_to_image, possibly composed with a scan-to-scan motion) into
// `into`; a point replaces the pixel's value only when strictly nearer, so ties keep the earlier point.
void project_points(const std::vector<LidarPoint>& points, const Mat34& M, double min_depth, double max_depth,
                    ProjectedDepth* into, int64_t index_offset = 0);

// Occlusion filter: pixel p with depth d is dropped when some pixel q with |q.row − p.row| ≤ radius and
// |q.col − p.col| ≤ radius holds a depth d' > 0 with d' < (1 − margin) · d (a clearly nearer surface,
// so p saw through it from another viewpoint). Reads the input only, so the result does not depend
// on the scan order.
ProjectedDepth occlusion_filter(const ProjectedDepth& in, int radius, double margin);

}  // namespace mondi::data
