#pragma once
// Depth-completion evaluation protocol (docs/reference-behaviour.md §Evaluation). Pixels counted: g > 0 and
// min_depth < g < max_depth (strict). Per image, with d̂ the prediction and g the ground truth
// (metres) over the N counted pixels:
//   MAE   = (1/N) Σ |1000 d̂ − 1000 g|                      (mm)
//   RMSE  = sqrt((1/N) Σ (1000 d̂ − 1000 g)²)               (mm)
//   iMAE  = (1/N) Σ |1/(0.001 g) − 1/(0.001 d̂)|            (1/km)
//   iRMSE = sqrt((1/N) Σ (1/(0.001 g) − 1/(0.001 d̂))²)     (1/km)
// The bounds are compared in the ground truth's precision (float32 maps: float32, as numpy/torch
// compare a float32 array with a Python float). Sums are accumulated in double.
// The dataset score is the arithmetic mean of the per-image values (std with ddof = 0, as numpy).
// Predictions are not clipped; a prediction <= 0 at a counted pixel makes the inverse metrics
// infinite, exactly as in the reference (counted in n_nonpositive so callers can warn).
#include <cstdint>
#include <string>
#include <vector>

#include "engine/tensor.h"

namespace mondi::eval {

struct EvalRange {
  double min_depth = 0.0, max_depth = 100.0;  // strict bounds, metres
};
inline constexpr EvalRange kVoidRange{0.2, 5.0};
inline constexpr EvalRange kKittiRange{0.0, 100.0};
// "void", "kitti" or "MIN,MAX" (metres); throws std::invalid_argument naming the text otherwise.
EvalRange parse_eval_range(const std::string& text);

struct DepthMetrics {
  double mae = 0, rmse = 0, imae = 0, irmse = 0;  // mm, mm, 1/km, 1/km
  int64_t n_pixels = 0;                           // counted pixels (0: metrics undefined, NaN)
  int64_t n_nonpositive = 0;                      // counted pixels with d̂ <= 0
};

// pred, gt: [H][W] (float32 or float64), metres. Throws std::invalid_argument on a shape mismatch
// or a non-finite prediction at a counted pixel.
DepthMetrics evaluate_depth(const Tensor& pred, const Tensor& gt, EvalRange range);

// Per-pixel absolute error |d̂ − g| in metres at counted pixels, 0 elsewhere, and the counted mask.
Tensor abs_error_map(const Tensor& pred, const Tensor& gt, EvalRange range, Tensor* mask = nullptr);

struct MetricSummary {
  DepthMetrics mean, std;      // over the images with n_pixels > 0
  int64_t n_images = 0;        // images averaged
  int64_t n_skipped = 0;       // images without any counted pixel
};
MetricSummary summarize(const std::vector<DepthMetrics>& per_image);

}  // namespace mondi::eval
