#pragma once
// Shape ops. `axis` may be negative (−1 = channels for NHWC).
#include <vector>

#include "engine/autograd.h"

namespace mondi {

Var concat(const std::vector<Var>& xs, int axis = -1);
std::vector<Var> split(const Var& x, const std::vector<int64_t>& sizes, int axis = -1);
Var slice(const Var& x, int axis, int64_t start, int64_t length);
Var reshape(const Var& x, const Shape& shape);
// Nearest-neighbour resize of [N][H][W][C] to [N][Ho][Wo][C] with src = ⌊dst·in/out⌋
// (PyTorch's legacy "nearest"); backward sums each output's gradient into its source pixel.
Var resize_nearest(const Var& x, int64_t Ho, int64_t Wo);

}  // namespace mondi
