#include "engine/ops_reduce.h"

#include <algorithm>
#include <stdexcept>
#include <vector>

#include "engine/dispatch.h"
#include "engine/op_profile.h"

namespace mondi {
namespace {

constexpr int64_t kChunk = 1 << 14;

// Σ x in double: fixed chunks summed in parallel, partial sums combined in chunk order.
template <class T> double sum_fixed_order(const T* x, int64_t n) {
  const int64_t chunks = (n + kChunk - 1) / kChunk;
  std::vector<double> part(std::max<int64_t>(chunks, 1), 0.0);
#pragma omp parallel for schedule(static) if (chunks > 1)
  for (int64_t c = 0; c < chunks; ++c) {
    double acc = 0;
    const int64_t e = std::min(n, (c + 1) * kChunk);
    for (int64_t i = c * kChunk; i < e; ++i) acc += double(x[i]);
    part[c] = acc;
  }
  double s = 0;
  for (double p : part) s += p;
  return s;
}

Var sum_scaled(const Var& x, double scale, const char* name) {
  const ProfileScope prof(name);
  Tensor y = Tensor::empty({1}, x.dtype());
  dispatch(x.dtype(), [&](auto t) {
    using T = decltype(t);
    y.data<T>()[0] = T(sum_fixed_order(x.value().data<T>(), x.numel()) * scale);
  });
  return record_op(name, y, {x}, [x, scale](const Tensor& g) {
    if (!x.requires_grad()) return;
    dispatch(g.dtype(), [&](auto t) {
      using T = decltype(t);
      const T gv = T(double(g.data<T>()[0]) * scale);
      T* d = x.grad().data<T>();
      const int64_t n = x.numel();
#pragma omp parallel for schedule(static)
      for (int64_t i = 0; i < n; ++i) d[i] += gv;
    });
  });
}

Var reduce_axes(const Var& x, const std::vector<int>& axes, bool mean, const char* name) {
  const ProfileScope prof(name);
  const int r = x.value().rank();
  Shape out = x.shape();
  int64_t count = 1;
  for (int a : axes) {
    int b = a < 0 ? a + r : a;
    if (b < 0 || b >= r) throw std::invalid_argument(std::string(name) + ": axis out of range for " + shape_str(out));
    if (out[b] == 1 && x.shape()[b] != 1) throw std::invalid_argument(std::string(name) + ": repeated axis");
    count *= x.shape()[b];
    out[b] = 1;
  }
  Tensor y = Tensor::zeros(out, x.dtype());
  reduce_add_to_shape(x.value(), y);
  const double scale = mean ? 1.0 / double(count) : 1.0;
  if (mean)
    dispatch(y.dtype(), [&](auto t) {
      using T = decltype(t);
      T* p = y.data<T>();
      for (int64_t i = 0; i < y.numel(); ++i) p[i] = T(double(p[i]) * scale);
    });
  return record_op(name, y, {x}, [x, scale, out](const Tensor& g) {
    if (!x.requires_grad()) return;
    // Broadcast g (shape `out`) back over the reduced axes.
    const Shape& s = x.shape();
    const int r = int(s.size());
    std::vector<int64_t> xs(r), gs(r);
    for (int i = r - 1, a = 1, b = 1; i >= 0; --i) {
      xs[i] = a;
      gs[i] = out[i] == 1 ? 0 : b;
      a *= s[i];
      b *= out[i];
    }
    dispatch(g.dtype(), [&](auto t) {
      using T = decltype(t);
      const T* pg = g.data<T>();
      T* d = x.grad().data<T>();
      const int64_t n = x.numel();
#pragma omp parallel for schedule(static)
      for (int64_t i = 0; i < n; ++i) {
        int64_t rem = i, go = 0;
        for (int k = 0; k < r; ++k) {
          int64_t idx = rem / xs[k];
          rem -= idx * xs[k];
          go += idx * gs[k];
        }
        d[i] += T(double(pg[go]) * scale);
      }
    });
  });
}

}  // namespace

Var sum(const Var& x) { return sum_scaled(x, 1.0, "sum"); }
Var mean(const Var& x) {
  if (x.numel() == 0) throw std::invalid_argument("mean: empty tensor");
  return sum_scaled(x, 1.0 / double(x.numel()), "mean");
}
Var sum(const Var& x, const std::vector<int>& axes) { return reduce_axes(x, axes, false, "sum_axes"); }
Var mean(const Var& x, const std::vector<int>& axes) { return reduce_axes(x, axes, true, "mean_axes"); }

}  // namespace mondi
