#include "engine/ops_elementwise.h"

#include <cmath>
#include <stdexcept>
#include <vector>

#include "engine/dispatch.h"
#include "engine/op_profile.h"

namespace mondi {

Shape broadcast_shape(const Shape& a, const Shape& b, const char* what) {
  if (a.size() != b.size())
    throw std::invalid_argument(std::string(what) + ": ranks differ, " + shape_str(a) + " vs " + shape_str(b));
  Shape out(a.size());
  for (size_t i = 0; i < a.size(); ++i) {
    if (a[i] == b[i] || b[i] == 1) out[i] = a[i];
    else if (a[i] == 1) out[i] = b[i];
    else throw std::invalid_argument(std::string(what) + ": cannot broadcast " + shape_str(a) + " with " + shape_str(b));
  }
  return out;
}

void reduce_add_to_shape(const Tensor& src, Tensor& dst) {
  const Shape& from = src.shape();
  const Shape& to = dst.shape();
  if (from.size() != to.size()) throw std::invalid_argument("reduce_add_to_shape: rank mismatch");
  check_dtype(src, dst.dtype(), "reduce_add_to_shape");
  if (from == to) {
    dst.add_(src);
    return;
  }
  const int r = int(from.size());
  std::vector<int64_t> sstride(r), dstride(r);
  for (int i = r - 1, s = 1, d = 1; i >= 0; --i) {
    sstride[i] = s;
    dstride[i] = d;
    s *= from[i];
    d *= to[i];
  }
  std::vector<int> red;  // reduced dims
  int64_t fibre = 1;
  for (int i = 0; i < r; ++i)
    if (to[i] == 1 && from[i] != 1) {
      red.push_back(i);
      fibre *= from[i];
    }
  if (r > 8) throw std::invalid_argument("reduce_add_to_shape: rank > 8");
  bool suffix = !red.empty();
  for (size_t q = 0; q < red.size(); ++q) suffix = suffix && red[q] == r - int(red.size()) + int(q);
  for (int i = red.empty() ? r : red.front(); i < r && suffix; ++i) suffix = to[i] == 1;
  dispatch(src.dtype(), [&](auto t) {
    using T = decltype(t);
    const T* s = src.data<T>();
    T* d = dst.data<T>();
    const int64_t n = dst.numel();
#pragma omp parallel for schedule(static)
    for (int64_t j = 0; j < n; ++j) {
      int64_t base = 0, rem = j;
      for (int i = 0; i < r; ++i) {
        int64_t idx = rem / dstride[i];
        rem -= idx * dstride[i];
        base += idx * sstride[i];
      }
      double acc = 0;
      if (suffix) {  // the fibre is contiguous
        for (int64_t k = 0; k < fibre; ++k) acc += double(s[base + k]);
        d[j] += T(acc);
        continue;
      }
      int64_t ctr[8] = {0, 0, 0, 0, 0, 0, 0, 0};
      int64_t off = 0;
      for (int64_t k = 0; k < fibre; ++k) {
        acc += double(s[base + off]);
        for (int q = int(red.size()) - 1; q >= 0; --q) {  // odometer over the reduced dims
          int dim = red[q];
          off += sstride[dim];
          if (++ctr[q] < from[dim]) break;
          off -= sstride[dim] * from[dim];
          ctr[q] = 0;
        }
      }
      d[j] += T(acc);
    }
  });
}

namespace {

// Applies out = f(a, b) with broadcasting.
template <class T, class F> Tensor binary_forward(const Tensor& a, const Tensor& b, const Shape& out_shape, F f) {
  Tensor out = Tensor::empty(out_shape, a.dtype());
  const T* pa = a.data<T>();
  const T* pb = b.data<T>();
  T* po = out.data<T>();
  const int64_t n = out.numel();
  if (a.shape() == out_shape && b.shape() == out_shape) {
#pragma omp parallel for schedule(static)
    for (int64_t i = 0; i < n; ++i) po[i] = f(pa[i], pb[i]);
    return out;
  }
  const int r = int(out_shape.size());
  std::vector<int64_t> ostride(r), astride(r), bstride(r);
  for (int i = r - 1, s = 1, sa = 1, sb = 1; i >= 0; --i) {
    ostride[i] = s;
    astride[i] = a.shape()[i] == 1 ? 0 : sa;
    bstride[i] = b.shape()[i] == 1 ? 0 : sb;
    s *= out_shape[i];
    sa *= a.shape()[i];
    sb *= b.shape()[i];
  }
  // Rows of the innermost dim are contiguous in the output; broadcast inputs step by 0 or 1.
  const int64_t inner = out_shape[r - 1], rows = n / inner;
  const int64_t ai = astride[r - 1], bi = bstride[r - 1];
#pragma omp parallel for schedule(static)
  for (int64_t row = 0; row < rows; ++row) {
    int64_t rem = row * inner, oa = 0, ob = 0;
    for (int i = 0; i < r - 1; ++i) {
      int64_t idx = rem / ostride[i];
      rem -= idx * ostride[i];
      oa += idx * astride[i];
      ob += idx * bstride[i];
    }
    T* o = po + row * inner;
    for (int64_t k = 0; k < inner; ++k) o[k] = f(pa[oa + k * ai], pb[ob + k * bi]);
  }
  return out;
}

// Gradient of a broadcast binary op: local derivative g(a, b) per output element, times gout,
// reduced to the input's shape.
template <class T, class G>
void binary_backward(const Tensor& gout, const Tensor& a, const Tensor& b, const Var& target, G g) {
  Tensor full = binary_forward<T>(a, b, gout.shape(), g);  // ∂out/∂input at each output element
  T* pf = full.data<T>();
  const T* pg = gout.data<T>();
  const int64_t n = full.numel();
#pragma omp parallel for schedule(static)
  for (int64_t i = 0; i < n; ++i) pf[i] *= pg[i];
  reduce_add_to_shape(full, target.grad());
}

void check_binary(const Var& a, const Var& b, const char* what) {
  if (!a.defined() || !b.defined()) throw std::invalid_argument(std::string(what) + ": undefined input");
  if (a.dtype() != b.dtype())
    throw std::invalid_argument(std::string(what) + ": dtypes differ (" + dtype_name(a.dtype()) + " vs " +
                                dtype_name(b.dtype()) + ")");
}

}  // namespace

Var add(const Var& a, const Var& b) {
  const ProfileScope prof("add");
  check_binary(a, b, "add");
  Shape s = broadcast_shape(a.shape(), b.shape(), "add");
  Tensor y = dispatch(a.dtype(), [&](auto t) {
    using T = decltype(t);
    return binary_forward<T>(a.value(), b.value(), s, [](T x, T z) { return x + z; });
  });
  return record_op("add", y, {a, b}, [a, b](const Tensor& g) {
    if (a.requires_grad()) reduce_add_to_shape(g, a.grad());
    if (b.requires_grad()) reduce_add_to_shape(g, b.grad());
  });
}

Var sub(const Var& a, const Var& b) {
  const ProfileScope prof("sub");
  check_binary(a, b, "sub");
  Shape s = broadcast_shape(a.shape(), b.shape(), "sub");
  Tensor y = dispatch(a.dtype(), [&](auto t) {
    using T = decltype(t);
    return binary_forward<T>(a.value(), b.value(), s, [](T x, T z) { return x - z; });
  });
  return record_op("sub", y, {a, b}, [a, b](const Tensor& g) {
    if (a.requires_grad()) reduce_add_to_shape(g, a.grad());
    if (b.requires_grad()) {
      Tensor ng = g.clone();
      dispatch(ng.dtype(), [&](auto t) {
        using T = decltype(t);
        T* p = ng.data<T>();
        for (int64_t i = 0; i < ng.numel(); ++i) p[i] = -p[i];
      });
      reduce_add_to_shape(ng, b.grad());
    }
  });
}

Var mul(const Var& a, const Var& b) {
  const ProfileScope prof("mul");
  check_binary(a, b, "mul");
  Shape s = broadcast_shape(a.shape(), b.shape(), "mul");
  Tensor y = dispatch(a.dtype(), [&](auto t) {
    using T = decltype(t);
    return binary_forward<T>(a.value(), b.value(), s, [](T x, T z) { return x * z; });
  });
  return record_op("mul", y, {a, b}, [a, b](const Tensor& g) {
    dispatch(g.dtype(), [&](auto t) {
      using T = decltype(t);
      if (a.requires_grad()) binary_backward<T>(g, a.value(), b.value(), a, [](T, T z) { return z; });
      if (b.requires_grad()) binary_backward<T>(g, a.value(), b.value(), b, [](T x, T) { return x; });
    });
  });
}

Var div(const Var& a, const Var& b) {
  const ProfileScope prof("div");
  check_binary(a, b, "div");
  Shape s = broadcast_shape(a.shape(), b.shape(), "div");
  Tensor y = dispatch(a.dtype(), [&](auto t) {
    using T = decltype(t);
    return binary_forward<T>(a.value(), b.value(), s, [](T x, T z) { return x / z; });
  });
  return record_op("div", y, {a, b}, [a, b](const Tensor& g) {
    dispatch(g.dtype(), [&](auto t) {
      using T = decltype(t);
      if (a.requires_grad()) binary_backward<T>(g, a.value(), b.value(), a, [](T, T z) { return T(1) / z; });
      if (b.requires_grad()) binary_backward<T>(g, a.value(), b.value(), b, [](T x, T z) { return -x / (z * z); });
    });
  });
}

Var add_scalar(const Var& a, double s) {
  const ProfileScope prof("add_scalar");
  Tensor y = dispatch(a.dtype(), [&](auto t) {
    using T = decltype(t);
    return unary_map(a.value(), [s](T x) { return x + T(s); });
  });
  return record_op("add_scalar", y, {a}, [a](const Tensor& g) {
    if (a.requires_grad()) a.grad().add_(g);
  });
}

Var mul_scalar(const Var& a, double s) {
  const ProfileScope prof("mul_scalar");
  Tensor y = dispatch(a.dtype(), [&](auto t) {
    using T = decltype(t);
    return unary_map(a.value(), [s](T x) { return x * T(s); });
  });
  return record_op("mul_scalar", y, {a}, [a, s, y](const Tensor& g) {
    dispatch(g.dtype(), [&](auto t) {
      using T = decltype(t);
      unary_backward(a, y, g, [s](T, T) { return T(s); });
    });
  });
}

Var neg(const Var& a) { return mul_scalar(a, -1.0); }

#define MONDI_UNARY(NAME, FWD, DERIV)                                                   \
  Var NAME(const Var& a) {                                                               \
    const ProfileScope prof(#NAME);                                                      \
    Tensor y = dispatch(a.dtype(), [&](auto t) {                                         \
      using T = decltype(t);                                                             \
      return unary_map(a.value(), [](T x) { return FWD; });                              \
    });                                                                                  \
    return record_op(#NAME, y, {a}, [a, y](const Tensor& g) {                            \
      dispatch(g.dtype(), [&](auto t) {                                                  \
        using T = decltype(t);                                                           \
        unary_backward(a, y, g, [](T x, T y) { (void)x; (void)y; return DERIV; });       \
      });                                                                                \
    });                                                                                  \
  }

// d|x|/dx = sign(x) (0 at 0); d e^x = e^x; d log x = 1/x; d √x = 1/(2√x); d x² = 2x.
MONDI_UNARY(abs, std::abs(x), T(x > 0) - T(x < 0))
MONDI_UNARY(exp, std::exp(x), y)
MONDI_UNARY(log, std::log(x), T(1) / x)
MONDI_UNARY(sqrt, std::sqrt(x), T(0.5) / y)
MONDI_UNARY(square, x * x, T(2) * x)
#undef MONDI_UNARY

Var clamp(const Var& a, double lo, double hi) {
  const ProfileScope prof("clamp");
  Tensor y = dispatch(a.dtype(), [&](auto t) {
    using T = decltype(t);
    return unary_map(a.value(), [lo, hi](T x) { return std::min(std::max(x, T(lo)), T(hi)); });
  });
  return record_op("clamp", y, {a}, [a, y, lo, hi](const Tensor& g) {
    dispatch(g.dtype(), [&](auto t) {
      using T = decltype(t);
      unary_backward(a, y, g, [lo, hi](T x, T) { return T(x > T(lo) && x < T(hi)); });
    });
  });
}

Var stop_gradient(const Var& a) { return Var(a.value(), false); }

}  // namespace mondi
