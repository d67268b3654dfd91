#pragma once
// Internal helpers for op implementations: dtype dispatch and strided index iteration.
#include <stdexcept>

#include "engine/tensor.h"

namespace mondi {

// Calls f(T{}) with T = float or double according to `dt`.
template <class F> decltype(auto) dispatch(DType dt, F&& f) {
  if (dt == DType::F32) return f(float{});
  return f(double{});
}

// Sums `src` (shape `from`) down to `to` (same rank, each dim equal or 1), adding into dst.
// Every destination element sums its fibre in row-major order: the result does not depend on the
// thread count.
void reduce_add_to_shape(const Tensor& src, Tensor& dst);

}  // namespace mondi
