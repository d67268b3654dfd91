#pragma once
// Colour map for depth, error and confidence maps: a turbo-like rainbow (dark blue → blue → cyan →
// green → yellow → orange → red → dark red), defined here as a piecewise-linear curve through 10
// anchor colours (our own approximation of the look of Google's Turbo, not its published table).
#include <cstdint>

#include "engine/png.h"
#include "engine/tensor.h"

namespace mondi {

struct Rgb8 {
  uint8_t r, g, b;
};

// t in [0, 1] (clamped; NaN maps to black).
Rgb8 colormap_turbo(double t);

// [H][W] map → RGB image: value v maps to t = (v − lo)/(hi − lo) (lo < hi required). Pixels where
// `mask` (optional, [H][W]) is 0 and non-finite values are black. invert = true flips the scale
// (near = red for depth: pass lo = far, hi = near, or set invert).
Image8 colorize(const Tensor& map_hw, double lo, double hi, const Tensor* mask = nullptr, bool invert = false);

}  // namespace mondi
