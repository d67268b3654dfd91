#pragma once
// The evaluation montage (`mondi eval --montage`): a few test frames in one picture, one row per frame:
// image, sparse points, each teacher, the student, ground truth, |student − gt|, the teacher closest to
// the ground truth, and where the student beats every teacher.
//
// Over the pixels the protocol counts (g > 0, min < g < max; metrics.h), with s the student and d_j
// teacher j:
//   closest(p) = argmin_j |d_j(p) − g(p)| (the lowest j on ties), coloured turbo((j + 0.5)/M) as the
//                winning teacher is in the training summaries;
//   beats(p)   = |s(p) − g(p)| < |d_j(p) − g(p)| for every j, congruence.h's better_than_all (white; grey
//                where it does not);
// uncounted pixels are black in both. Labels give each frame's MAE (mm) of every teacher and of the
// student, and its beats-all share.
//
// Colour ranges, shared by every row: depth, the 2nd to 98th percentile of the ground truth and the
// student over all frames (engine/montage.h depth_color_range), near = red; error, 0 to the 98th
// percentile of |s − g| over the counted pixels of all frames (at least 1 cm).
//
// Test frames have no adjacent views, so the selection (distilled depth, winning teacher, Q) cannot be
// shown for them; the training summaries (summaries/step<N>.png) show it on training crops.
// Frames wider than max_panel_width are shown subsampled by the smallest integer factor f that fits:
// panel pixel (x, y) is frame pixel (f·x, f·y), so edges stay sharp; the sparse panel shows the first
// point of each f×f block instead, so no point is lost. Statistics use every pixel.
#include <cstddef>
#include <string>
#include <vector>

#include "engine/montage.h"
#include "engine/png.h"
#include "engine/tensor.h"
#include "train/eval/metrics.h"

namespace mondi::eval {

struct EvalFrame {
  std::string name;                      // shown in the image panel's label
  Tensor image;                          // [H][W][3], values 0..255
  Tensor sparse, student, ground_truth;  // [H][W] metres, 0 = none
  std::vector<Tensor> teachers;          // [H][W] metres, one per teacher
};

struct EvalMontageOptions {
  std::vector<std::string> teacher_names;  // one per teacher
  EvalRange range;
  std::string title;                       // first line of the picture's title
  int max_panel_width = 320;
};

// Throws std::invalid_argument (naming the frame) when a map's size differs from its image's or a
// frame's teacher count from the names'.
Image8 eval_montage(const std::vector<EvalFrame>& frames, const EvalMontageOptions& opt,
                    MontageLayout* layout = nullptr);

// `count` (≥ 1) indices spread evenly over [0, n): round(k·(n − 1)/(count − 1)) for k < count, or just
// 0 when count = 1; every index 0..n − 1 when count ≥ n.
std::vector<std::size_t> spread_frames(std::size_t n, std::size_t count);

}  // namespace mondi::eval
