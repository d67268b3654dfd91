#pragma once
// Readers and writers for the reference's per-file formats (docs/reference-behaviour.md §Files):
//   image triplet  one RGB PNG of width 3W = [I_{t-δ} | I_t | I_{t+δ}]
//   depth          16-bit PNG, metres = value / 256, 0 = missing
//   validity map   16-bit PNG with {0, 256} (any non-zero value counts as valid)
//   intrinsics     3x3 K as .npy (9 values) or as plain text (9 numbers)
//   focal·baseline .npy of 2 values [f, B]
//   relative poses text file of two 4x4 row-major matrices T_{t->t-1} then T_{t->t+1} (metres;
//                  X_tau = T_{t->tau} X_t), written by `mondi synth` and `mondi import-rgbd`
// Every image and depth map may also be a PGM/PPM file (engine/image_file.h). Every error names the file.
#include <array>
#include <string>

#include "engine/tensor.h"

namespace mondi::data {

using Mat3 = std::array<double, 9>;   // row-major
using Mat4 = std::array<double, 16>;  // row-major

struct ImageTriplet {
  Tensor prev, cur, next;  // each [H][W][3], float 0..255
};

ImageTriplet read_image_triplet(const std::string& path);
void write_image_triplet(const std::string& path, const Tensor& prev, const Tensor& cur, const Tensor& next);
Tensor read_image(const std::string& path);                     // [H][W][3], float 0..255
void write_image(const std::string& path, const Tensor& image);  // [H][W][3], rounded and clamped to 0..255

Tensor read_depth(const std::string& path);                      // [H][W] metres
void write_depth(const std::string& path, const Tensor& depth);  // floor(d·256)
Tensor read_validity(const std::string& path);                   // [H][W] in {0, 1}
void write_validity(const std::string& path, const Tensor& validity);  // {0, 256}
Tensor validity_from_depth(const Tensor& depth);                 // 1[z > 0]

// Throws naming `what` unless K is a pinhole matrix [[fx, s, cx], [0, fy, cy], [0, 0, 1]] with finite
// entries and fx, fy > 0 (so det K = fx·fy > 0: never singular).
void check_pinhole(const Mat3& K, const std::string& what);
Mat3 read_intrinsics(const std::string& path);  // .npy or text, by extension
void write_intrinsics_npy(const std::string& path, const Mat3& K);  // float32 3x3, as the reference saves it
void write_intrinsics_txt(const std::string& path, const Mat3& K);
std::array<double, 2> read_focal_baseline(const std::string& path);
void write_focal_baseline(const std::string& path, const std::array<double, 2>& fb);

struct RelativePoses {
  Mat4 to_prev, to_next;  // T_{t->t-1}, T_{t->t+1}
};
RelativePoses read_pose_file(const std::string& path);
void write_pose_file(const std::string& path, const RelativePoses& poses);

Mat4 mat4_identity();
Mat4 mat4_mul(const Mat4& a, const Mat4& b);
Mat4 mat4_rigid_inverse(const Mat4& T);  // [R t; 0 1]^-1 = [R^T, -R^T t; 0 1]

}  // namespace mondi::data
