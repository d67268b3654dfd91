#pragma once
// Large-window pooling ops (autograd wrappers of kernels/pool.h). API declared by the lead; implemented
// by helper "photometric" in engine/ops_pool.cpp (additions welcome, please keep these signatures).
#include "engine/autograd.h"

namespace mondi {

// Stride-1 s×s max pooling (padding ignored) of x [N][H][W][C]; gradient to the arg-max.
Var max_pool_same(const Var& x, int s);
// Stride-1 s×s "smallest non-zero value in the window, 0 if none" (the S2D min pool, spec §1.3).
Var min_nonzero_pool_same(const Var& x, int s);

}  // namespace mondi
