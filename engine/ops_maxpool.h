#pragma once
#include "engine/autograd.h"

namespace mondi {

// k×k max pooling with stride and padding (padding never wins, like PyTorch's −∞ padding),
// NHWC. Backward routes each output gradient to the first (row-major) arg-max of its window.
Var max_pool2d(const Var& x, int k, int stride, int pad);

}  // namespace mondi
