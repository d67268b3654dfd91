#pragma once
// One training or evaluation sample as the data loader hands it over, before batching. Images are
// [H][W][3] float tensors with integral values 0..255 (the reference converts to uint8 for the
// photometric augmentations and divides by 255 afterwards; Batch holds the /255 images); depth-like
// maps are [H][W] float tensors in metres with 0 = missing.
#include <array>
#include <cstdint>
#include <string>

#include "engine/tensor.h"
#include "train/data/formats.h"

namespace mondi::data {

struct Sample {
  int64_t index = -1;  // position in the dataset's lists
  int stream = 0;      // camera used as "0": 0 = left / only camera, 1 = right (KITTI swap)
  bool flipped = false;  // horizontally flipped by the KITTI swap augmentation

  Tensor image;                    // I_t
  Tensor image_prev, image_next;   // I_{t-δ}, I_{t+δ}; undefined for single-frame (eval) samples
  Tensor image_stereo;             // other camera's I_t (KITTI); undefined otherwise
  Tensor sparse_depth;             // z
  Tensor validity;                 // v = 1[z > 0] of the loaded z (or the shipped validity map)
  Tensor ground_truth;             // undefined when no ground-truth list is given
  Tensor teachers;                 // [M][H][W]; undefined when M = 0

  Mat3 K{};                             // intrinsics of camera "0", cropped/shifted with the image
  std::array<double, 2> focal_baseline{0.0, 0.0};  // [f, B] (VOID: [0, 0])
  bool has_pose = false;                // true relative poses from a pose list (synthetic data)
  Mat4 T_to_prev{}, T_to_next{};        // T_{t->t-1}, T_{t->t+1}

  std::string image_path;  // for messages

  bool has_triplet() const { return image_prev.defined(); }
  int64_t height() const { return image.dim(0); }
  int64_t width() const { return image.dim(1); }
  int n_teachers() const { return teachers.defined() ? int(teachers.dim(0)) : 0; }
};

}  // namespace mondi::data
