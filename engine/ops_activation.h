#pragma once
#include "engine/autograd.h"

namespace mondi {

Var relu(const Var& x);                           // max(x, 0); gradient 0 at x ≤ 0
Var leaky_relu(const Var& x, double slope = 0.2);  // x > 0 ? x : slope·x
Var sigmoid(const Var& x);                        // σ(x); σ' = σ(1−σ)

}  // namespace mondi
