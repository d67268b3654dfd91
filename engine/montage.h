#pragma once
// Labelled picture grids: panels (an image with a label above it) laid out in rows and columns under
// an optional title, with legends (colour bars, swatch lists) flowed left to right below the grid.
// Also the helpers the depth pictures share: nearest-neighbour upscaling, depth maps and sparse
// points in turbo colours, and a robust value range from percentiles.
#include <cstdint>
#include <string>
#include <vector>

#include "engine/colormap.h"
#include "engine/png.h"
#include "engine/tensor.h"

namespace mondi {

struct Panel {
  std::string label;
  Image8 image;  // grey (C = 1) or RGB
};

struct MontageOptions {
  std::string title;          // one line above the grid ("" = none)
  int columns = 4;            // panels per row (clamped to [1, number of panels])
  int text_scale = 1;
  int pad = 4;                // pixels between and around cells
  std::vector<Image8> legends;  // drawn below the grid, left to right, wrapping to new lines
};

struct Rect {
  int x = 0, y = 0, w = 0, h = 0;
};
struct MontageLayout {
  int columns = 0, rows = 0;
  std::vector<Rect> panels;   // where each panel's image was drawn
  std::vector<Rect> labels;   // where each panel's label was drawn
  std::vector<Rect> legends;  // where each legend was drawn
};

// Panel i sits in row i / columns, column i % columns; every cell is as wide as the widest panel and
// as high as the highest plus its label strip. The picture is as wide as the grid, the title or the
// widest legend (whichever is widest) plus padding.
Image8 compose_montage(const std::vector<Panel>& panels, const MontageOptions& opt, MontageLayout* layout = nullptr);

// Each pixel repeated k×k times (k ≥ 1).
Image8 upscale_nearest(const Image8& img, int k);

// An [H][W][3] tensor with values in [0, max_value] as an RGB image (rounded, clamped).
Image8 rgb_tensor_to_image(const Tensor& hw3, double max_value);

// Depth [H][W] in metres → turbo RGB at k× size, near = red: t = (hi − d)/(hi − lo), clamped.
// Pixels with d ≤ 0 or non-finite are `background`. point_radius > 0 draws every valid pixel as a
// square of (2r + 1)·k pixels a side centred on it (so sparse points stay visible).
Image8 depth_image(const Tensor& depth_hw, double lo, double hi, int k = 1, int point_radius = 0,
                   Rgb8 background = {0, 0, 0});
// A [H][W] map → turbo RGB at k× size with t = (v − lo)/(hi − lo); pixels where `mask` (optional) is
// 0 or v is non-finite are black.
Image8 value_image(const Tensor& map_hw, double lo, double hi, const Tensor* mask, int k = 1);

// The p_lo and p_hi percentiles (0 ≤ p ≤ 1) of the values v that are finite and > 0 in `maps`
// (each any shape), by nearest rank: sorted v[0..n−1], percentile p is v[round(p·(n−1))].
struct ValueRange {
  double lo = 0, hi = 0;
  int64_t count = 0;  // values taken into account
};
// The p percentile of `values` (non-empty) by the same nearest rank.
double percentile_of(std::vector<double> values, double p);
ValueRange percentile_range(const std::vector<const Tensor*>& maps, double p_lo, double p_hi);
// A colour range for depths: percentile_range(maps, 0.02, 0.98); with no valid value it is
// [fallback_lo, fallback_hi]; a range narrower than 1 cm is widened to 1 cm about its middle
// (never below 0).
ValueRange depth_color_range(const std::vector<const Tensor*>& maps, double fallback_lo, double fallback_hi);

}  // namespace mondi
