#pragma once
// Numerical gradient check in double precision.
//   loss(θ) = Σ r ⊙ f(inputs)  with a fixed random projection r,
// analytic gradients from backward() versus central differences (f(θ+h) − f(θ−h)) / 2h per element
// (all elements, or a deterministic random subset of `max_elements` per input). Also checks that
// backward ADDS into existing gradients (a second backward doubles them).
#include <functional>
#include <string>
#include <vector>

#include "engine/autograd.h"

namespace mondi {

struct GradcheckResult {
  double max_abs_err = 0, max_rel_err = 0;  // rel = |a−n| / max(1e-3·scale, |a|, |n|)
  std::string worst;                         // "input 1 element 17: analytic .. numeric .."
  bool accumulates = true;
  bool ok(double tol = 1e-6) const { return max_rel_err <= tol && accumulates; }
};

// `f` maps the (float64, requires-grad) inputs to one output Var.
GradcheckResult gradcheck(const std::function<Var(const std::vector<Var>&)>& f, const std::vector<Tensor>& inputs,
                          double h = 1e-6, int max_elements = 200, uint64_t seed = 1);

// Random float64 tensor with entries uniform in [lo, hi) from Rng(seed, stream).
Tensor random_tensor(const Shape& shape, uint64_t seed, double lo = -1, double hi = 1, DType dt = DType::F64);

}  // namespace mondi
