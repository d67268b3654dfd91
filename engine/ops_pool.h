#pragma once
// Stride-1 s×s pooling ops with padding ⌊s/2⌋ for odd s of any size (kernels/pool.h), NHWC, the
// sparse-to-dense module's pools (docs/reference-behaviour.md §S2D). Backward routes each output gradient to its source pixel:
// the first (row-major) max / non-zero min of the window; empty min windows (output 0) route nothing.
// float32 runs the fast van Herk/Gil-Werman kernel, float64 the reference.
#include "engine/autograd.h"

namespace mondi {

Var max_pool_stride1(const Var& x, int s);
// Smallest non-zero value in the window, 0 if none (min_nonzero_pool(z, 3) is the 3×3 min-dilation).
Var min_nonzero_pool(const Var& x, int s);

}  // namespace mondi
