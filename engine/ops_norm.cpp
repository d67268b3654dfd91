#include "engine/ops_norm.h"

#include <algorithm>
#include <cmath>
#include <optional>
#include <stdexcept>
#include <vector>

#include "engine/dispatch.h"
#include "engine/op_profile.h"
#include "engine/sample_scope.h"

namespace mondi {

// Per channel c over the M = N·H·W positions:  μ = Σx/M,  σ² = Σ(x−μ)²/M,  x̂ = (x−μ)/√(σ²+ε),
// y = γ x̂ + β.  Backward:  dβ = Σ dy,  dγ = Σ dy·x̂,
// dx = γ/√(σ²+ε) · (dy − dβ/M − x̂·dγ/M).
// Inside a SampleScope the tensor holds this process's slice of a larger batch: Σx, Σ(x−μ)², Σ dy and
// Σ dy·x̂ are formed per sample and summed over the whole batch in the fixed tree (engine/sample_scope.h),
// so M counts every sample of the batch and every process gets the same statistics and gradients.
Var batch_norm_train(const Var& x, const Var& gamma, const Var& beta, Tensor running_mean, Tensor running_var,
                     double momentum, double eps, const std::string& layer) {
  const ProfileScope prof("batch_norm_train");
  const int64_t C = x.dim(-1), M_local = x.numel() / C;
  std::optional<SampleBatch> scope;
  if (const SampleBatch* b = current_sample_batch()) {
    if (x.dim(0) != b->slice.size())
      throw std::invalid_argument(layer + ": input has " + std::to_string(x.dim(0)) + " samples, the sample scope " +
                                  std::to_string(b->slice.size()));
    scope = *b;
  }
  // Rows per sample, and the positions M over which the statistics run.
  const int64_t R = x.dim(0) > 0 ? M_local / x.dim(0) : 0;
  const int64_t M = scope ? R * scope->batch : M_local;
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
    if (!scope) {
      for (int64_t m = 0; m < M; ++m)
        for (int64_t c = 0; c < C; ++c) mu[c] += double(px[m * C + c]);
      for (int64_t c = 0; c < C; ++c) mu[c] /= double(M);
      for (int64_t m = 0; m < M; ++m)
        for (int64_t c = 0; c < C; ++c) {
          double d = double(px[m * C + c]) - mu[c];
          var[c] += d * d;
        }
    } else {
      // Each sample summed by one thread, over its rows in order: the sums do not depend on the thread count.
      const int64_t n = scope->slice.size();
      std::vector<double> parts(std::size_t(n * C), 0.0);
#pragma omp parallel for schedule(static)
      for (int64_t k = 0; k < n; ++k) {
        double* pk = parts.data() + k * C;
        for (int64_t m = k * R; m < (k + 1) * R; ++m)
          for (int64_t c = 0; c < C; ++c) pk[c] += double(px[m * C + c]);
      }
      sum_over_samples(*scope, parts.data(), C, mu.data());
      for (int64_t c = 0; c < C; ++c) mu[c] /= double(M);
      std::fill(parts.begin(), parts.end(), 0.0);
      const double* pmu = mu.data();
#pragma omp parallel for schedule(static)
      for (int64_t k = 0; k < n; ++k) {
        double* pk = parts.data() + k * C;
        for (int64_t m = k * R; m < (k + 1) * R; ++m)
          for (int64_t c = 0; c < C; ++c) {
            double d = double(px[m * C + c]) - pmu[c];
            pk[c] += d * d;
          }
      }
      sum_over_samples(*scope, parts.data(), C, var.data());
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
    for (int64_t m = 0; m < M_local; ++m)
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
  return record_op("batch_norm", y, {x, gamma, beta}, [x, gamma, beta, xhat, inv_std, C, M, M_local, R, scope](const Tensor& g) {
    dispatch(g.dtype(), [&](auto t) {
      using T = decltype(t);
      const T* pg = g.data<T>();
      const T* ph = xhat.data<T>();
      std::vector<double> dbeta(C, 0.0), dgamma(C, 0.0);
      if (!scope) {
        for (int64_t m = 0; m < M; ++m)
          for (int64_t c = 0; c < C; ++c) {
            dbeta[c] += double(pg[m * C + c]);
            dgamma[c] += double(pg[m * C + c]) * double(ph[m * C + c]);
          }
      } else {
        // Per sample [dβ | dγ], summed over the batch.
        const int64_t n = scope->slice.size();
        std::vector<double> parts(std::size_t(n * 2 * C), 0.0), total(std::size_t(2 * C));
#pragma omp parallel for schedule(static)
        for (int64_t k = 0; k < n; ++k) {
          double* pk = parts.data() + k * 2 * C;
          for (int64_t m = k * R; m < (k + 1) * R; ++m)
            for (int64_t c = 0; c < C; ++c) {
              pk[c] += double(pg[m * C + c]);
              pk[C + c] += double(pg[m * C + c]) * double(ph[m * C + c]);
            }
        }
        sum_over_samples(*scope, parts.data(), 2 * C, total.data());
        std::copy(total.begin(), total.begin() + C, dbeta.begin());
        std::copy(total.begin() + C, total.end(), dgamma.begin());
      }
      if (gamma.requires_grad())
        for (int64_t c = 0; c < C; ++c) gamma.grad().data<T>()[c] += T(dgamma[c]);
      if (beta.requires_grad())
        for (int64_t c = 0; c < C; ++c) beta.grad().data<T>()[c] += T(dbeta[c]);
      if (x.requires_grad()) {
        const T* pgm = gamma.value().data<T>();
        T* pd = x.grad().data<T>();
#pragma omp parallel for schedule(static)
        for (int64_t m = 0; m < M_local; ++m)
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
