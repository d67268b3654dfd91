#include "engine/ops_activation.h"

#include <cmath>

#include "engine/dispatch.h"

namespace mondi {
namespace {

template <class F> Tensor map(const Tensor& x, F f) {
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

// dx += gy ⊙ d(x, y).
template <class D> void backprop(const Var& x, const Tensor& y, const Tensor& gy, D d) {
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

}  // namespace

Var relu(const Var& x) {
  Tensor y = map(x.value(), [](auto v) { return v > 0 ? v : decltype(v)(0); });
  return record_op("relu", y, {x}, [x, y](const Tensor& g) {
    backprop(x, y, g, [](auto v, auto) { return v > 0 ? 1.0 : 0.0; });
  });
}

Var leaky_relu(const Var& x, double slope) {
  Tensor y = map(x.value(), [slope](auto v) { return v > 0 ? v : decltype(v)(slope) * v; });
  return record_op("leaky_relu", y, {x}, [x, y, slope](const Tensor& g) {
    backprop(x, y, g, [slope](auto v, auto) { return v > 0 ? 1.0 : slope; });
  });
}

Var sigmoid(const Var& x) {
  Tensor y = map(x.value(), [](auto v) {
    using T = decltype(v);
    return T(1) / (T(1) + std::exp(-v));
  });
  return record_op("sigmoid", y, {x}, [x, y](const Tensor& g) {
    backprop(x, y, g, [](auto, auto s) { return s * (decltype(s)(1) - s); });
  });
}

}  // namespace mondi
