#include "engine/ops_norm.h"

#include <cmath>
#include <stdexcept>
#include <vector>

#include "engine/dispatch.h"

namespace mondi {

// Per channel c over the M = N·H·W positions:  μ = Σx/M,  σ² = Σ(x−μ)²/M,  x̂ = (x−μ)/√(σ²+ε),
// y = γ x̂ + β.  Backward:  dβ = Σ dy,  dγ = Σ dy·x̂,
// dx = γ/√(σ²+ε) · (dy − dβ/M − x̂·dγ/M).
Var batch_norm_train(const Var& x, const Var& gamma, const Var& beta, Tensor running_mean, Tensor running_var,
                     double momentum, double eps, const std::string& layer) {
  const int64_t C = x.dim(-1), M = x.numel() / C;
  check_shape(gamma.value(), {C}, "batch_norm gamma");
  check_shape(beta.value(), {C}, "batch_norm beta");
  if (M < 2)
    throw std::invalid_argument(layer + ": expected more than 1 value per channel when training, got input of shape " +
                                shape_str(x.shape()) + " (N×H×W = 1; use a larger batch or input)");
  Tensor y = Tensor::empty(x.shape(), x.dtype());
  Tensor xhat = Tensor::empty(x.shape(), x.dtype());
  std::vector<double> inv_std(C);
  dispatch(x.dtype(), [&](auto t) {
    using T = decltype(t);
    const T* px = x.value().data<T>();
    std::vector<double> mu(C, 0.0), var(C, 0.0);
    // Channel statistics: rows of C, summed in row order (fixed), per channel in double.
    for (int64_t m = 0; m < M; ++m)
      for (int64_t c = 0; c < C; ++c) mu[c] += double(px[m * C + c]);
    for (int64_t c = 0; c < C; ++c) mu[c] /= double(M);
    for (int64_t m = 0; m < M; ++m)
      for (int64_t c = 0; c < C; ++c) {
        double d = double(px[m * C + c]) - mu[c];
        var[c] += d * d;
      }
    for (int64_t c = 0; c < C; ++c) {
      var[c] /= double(M);
      inv_std[c] = 1.0 / std::sqrt(var[c] + eps);
    }
    const T* pgm = gamma.value().data<T>();
    const T* pbt = beta.value().data<T>();
    T* py = y.data<T>();
    T* ph = xhat.data<T>();
#pragma omp parallel for schedule(static)
    for (int64_t m = 0; m < M; ++m)
      for (int64_t c = 0; c < C; ++c) {
        T h = T((double(px[m * C + c]) - mu[c]) * inv_std[c]);
        ph[m * C + c] = h;
        py[m * C + c] = pgm[c] * h + pbt[c];
      }
    if (running_mean.defined()) {
      T* rm = running_mean.data<T>();
      T* rv = running_var.data<T>();
      for (int64_t c = 0; c < C; ++c) {
        rm[c] = T((1 - momentum) * double(rm[c]) + momentum * mu[c]);
        rv[c] = T((1 - momentum) * double(rv[c]) + momentum * var[c] * double(M) / double(M - 1));
      }
    }
  });
  return record_op("batch_norm", y, {x, gamma, beta}, [x, gamma, beta, xhat, inv_std, C, M](const Tensor& g) {
    dispatch(g.dtype(), [&](auto t) {
      using T = decltype(t);
      const T* pg = g.data<T>();
      const T* ph = xhat.data<T>();
      std::vector<double> dbeta(C, 0.0), dgamma(C, 0.0);
      for (int64_t m = 0; m < M; ++m)
        for (int64_t c = 0; c < C; ++c) {
          dbeta[c] += double(pg[m * C + c]);
          dgamma[c] += double(pg[m * C + c]) * double(ph[m * C + c]);
        }
      if (gamma.requires_grad())
        for (int64_t c = 0; c < C; ++c) gamma.grad().data<T>()[c] += T(dgamma[c]);
      if (beta.requires_grad())
        for (int64_t c = 0; c < C; ++c) beta.grad().data<T>()[c] += T(dbeta[c]);
      if (x.requires_grad()) {
        const T* pgm = gamma.value().data<T>();
        T* pd = x.grad().data<T>();
#pragma omp parallel for schedule(static)
        for (int64_t m = 0; m < M; ++m)
          for (int64_t c = 0; c < C; ++c) {
            double v = double(pgm[c]) * inv_std[c] *
                       (double(pg[m * C + c]) - dbeta[c] / double(M) - double(ph[m * C + c]) * dgamma[c] / double(M));
            pd[m * C + c] += T(v);
          }
      }
    });
  });
}

}  // namespace mondi
