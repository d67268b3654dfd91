#pragma once
// Internal helpers for op implementations: dtype dispatch and strided index iteration.
#include <stdexcept>
#include <type_traits>

#include "engine/autograd.h"
#include "engine/tensor.h"

namespace mondi {

// Calls f(T{}) with T = float or double according to `dt`: for code that is the same for both types.
template <class F> decltype(auto) dispatch(DType dt, F&& f) {
  if (dt == DType::F32) return f(float{});
  return f(double{});
}

// The one rule for which kernel an op runs: float32 tensors run the fast kernel, float64 tensors (the
// gradient checks) run its plain *_ref twin. Calls kernel(T{}, fast) with (float, std::true_type) or
// (double, std::false_type):
//   run_kernel(dt, [&](auto t, auto fast) {
//     using T = decltype(t);
//     if constexpr (fast) kernels::k(n, x.data<T>()); else kernels::k_ref(n, x.data<T>());
//   });
template <class F> decltype(auto) run_kernel(DType dt, F&& kernel) {
  if (dt == DType::F32) return kernel(float{}, std::true_type{});
  return kernel(double{}, std::false_type{});
}

// y = f(x) element-wise, in x's dtype.
template <class F> Tensor unary_map(const Tensor& x, F f) {
  return dispatch(x.dtype(), [&](auto t) {
    using T = decltype(t);
    Tensor y = Tensor::empty(x.shape(), x.dtype());
    const T* px = x.data<T>();
    T* py = y.data<T>();
    const int64_t n = x.numel();
#pragma omp parallel for schedule(static)
    for (int64_t i = 0; i < n; ++i) py[i] = f(px[i]);
    return y;
  });
}

// dx += gy ⊙ d(x, y) element-wise (nothing when x needs no gradient).
template <class D> void unary_backward(const Var& x, const Tensor& y, const Tensor& gy, D d) {
  if (!x.requires_grad()) return;
  dispatch(x.dtype(), [&](auto t) {
    using T = decltype(t);
    const T* px = x.value().data<T>();
    const T* py = y.data<T>();
    const T* pg = gy.data<T>();
    T* pd = x.grad().data<T>();
    const int64_t n = x.numel();
#pragma omp parallel for schedule(static)
    for (int64_t i = 0; i < n; ++i) pd[i] += pg[i] * T(d(px[i], py[i]));
  });
}

// Sums `src` (shape `from`) down to `to` (same rank, each dim equal or 1), adding into dst.
// Every destination element sums its fibre in row-major order: the result does not depend on the
// thread count.
void reduce_add_to_shape(const Tensor& src, Tensor& dst);

}  // namespace mondi
