#pragma once
// Reductions. Sums run over fixed chunks combined in a fixed order (bitwise reproducible for any
// thread count); float inputs are accumulated in double.
#include <vector>

#include "engine/autograd.h"

namespace mondi {

Var sum(const Var& x);   // -> shape [1]
Var mean(const Var& x);  // -> shape [1]
// Sum / mean over `axes`, keeping them as size-1 dims (e.g. axes {1,2,3} of NHWC -> [N,1,1,1]).
Var sum(const Var& x, const std::vector<int>& axes);
Var mean(const Var& x, const std::vector<int>& axes);

}  // namespace mondi
