#include "model/teachers/harmonic_fill.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "model/teachers/teacher.h"

namespace mondi::teachers {

namespace {

// One level of the hierarchy: the operator (A x)_p = d_p x_p − Σ_{q~p} w_pq x_q on the free nodes of an
// h×w grid (w_pq = 0 when p or q is not free; d_p >= Σ_q w_pq, the excess couples p to fixed data).
struct Level {
  int H = 0, W = 0;
  std::vector<uint8_t> free;
  std::vector<double> d, wx, wy;  // wx: H·(W−1) edges (y,x)–(y,x+1); wy: (H−1)·W edges (y,x)–(y+1,x)
  std::vector<double> chol;       // coarsest level: dense Cholesky factor of A on the free nodes
  std::vector<int> index;         // coarsest level: node -> row of the dense system (−1 if not free)
  int n_free = 0;
};

void apply(const Level& L, const std::vector<double>& x, std::vector<double>& y) {
  const int H = L.H, W = L.W;
  for (int r = 0; r < H; ++r)
    for (int c = 0; c < W; ++c) {
      const std::size_t i = std::size_t(r) * W + c;
      if (!L.free[i]) {
        y[i] = 0;
        continue;
      }
      double s = L.d[i] * x[i];
      if (c > 0) s -= L.wx[std::size_t(r) * (W - 1) + c - 1] * x[i - 1];
      if (c < W - 1) s -= L.wx[std::size_t(r) * (W - 1) + c] * x[i + 1];
      if (r > 0) s -= L.wy[std::size_t(r - 1) * W + c] * x[i - W];
      if (r < H - 1) s -= L.wy[std::size_t(r) * W + c] * x[i + W];
      y[i] = s;
    }
}

// Gauss–Seidel sweep x_p ← (b_p + Σ_q w_pq x_q) / d_p, in row-major order or its reverse.
void gauss_seidel(const Level& L, const std::vector<double>& b, std::vector<double>& x, bool forward) {
  const int H = L.H, W = L.W;
  const std::size_t n = std::size_t(H) * W;
  for (std::size_t k = 0; k < n; ++k) {
    const std::size_t i = forward ? k : n - 1 - k;
    if (!L.free[i]) continue;
    const int r = int(i / W), c = int(i % W);
    double s = b[i];
    if (c > 0) s += L.wx[std::size_t(r) * (W - 1) + c - 1] * x[i - 1];
    if (c < W - 1) s += L.wx[std::size_t(r) * (W - 1) + c] * x[i + 1];
    if (r > 0) s += L.wy[std::size_t(r - 1) * W + c] * x[i - W];
    if (r < H - 1) s += L.wy[std::size_t(r) * W + c] * x[i + W];
    x[i] = s / L.d[i];
  }
}

// Galerkin coarsening A_c = Pᵀ A P with P the 2×2-block aggregation (each free fine node takes its
// block's value): d_I = Σ_{p∈I} d_p − 2 Σ_{p~q inside I} w_pq, w_IJ = Σ_{p∈I, q∈J, p~q} w_pq.
Level coarsen(const Level& F) {
  Level C;
  C.H = (F.H + 1) / 2;
  C.W = (F.W + 1) / 2;
  const int H = F.H, W = F.W, h = C.H, w = C.W;
  C.free.assign(std::size_t(h) * w, 0);
  C.d.assign(std::size_t(h) * w, 0.0);
  C.wx.assign(std::size_t(h) * std::max(w - 1, 0), 0.0);
  C.wy.assign(std::size_t(std::max(h - 1, 0)) * w, 0.0);
  for (int r = 0; r < H; ++r)
    for (int c = 0; c < W; ++c) {
      const std::size_t i = std::size_t(r) * W + c, I = std::size_t(r / 2) * w + c / 2;
      if (F.free[i]) {
        C.free[I] = 1;
        C.d[I] += F.d[i];
      }
    }
  for (int r = 0; r < H; ++r)
    for (int c = 0; c + 1 < W; ++c) {
      const double e = F.wx[std::size_t(r) * (W - 1) + c];
      if (e == 0) continue;
      if (c / 2 == (c + 1) / 2) C.d[std::size_t(r / 2) * w + c / 2] -= 2 * e;
      else C.wx[std::size_t(r / 2) * (w - 1) + c / 2] += e;
    }
  for (int r = 0; r + 1 < H; ++r)
    for (int c = 0; c < W; ++c) {
      const double e = F.wy[std::size_t(r) * W + c];
      if (e == 0) continue;
      if (r / 2 == (r + 1) / 2) C.d[std::size_t(r / 2) * w + c / 2] -= 2 * e;
      else C.wy[std::size_t(r / 2) * w + c / 2] += e;
    }
  return C;
}

void factor_coarsest(Level& L) {
  const std::size_t n = std::size_t(L.H) * L.W;
  L.index.assign(n, -1);
  int m = 0;
  for (std::size_t i = 0; i < n; ++i)
    if (L.free[i]) L.index[i] = m++;
  L.n_free = m;
  std::vector<double> A(std::size_t(m) * m, 0.0), e(n, 0.0), y(n);
  for (std::size_t j = 0; j < n; ++j) {
    if (!L.free[j]) continue;
    e[j] = 1;
    apply(L, e, y);
    e[j] = 0;
    for (std::size_t i = 0; i < n; ++i)
      if (L.free[i]) A[std::size_t(L.index[i]) * m + L.index[j]] = y[i];
  }
  for (int k = 0; k < m; ++k) {
    double s = A[std::size_t(k) * m + k];
    for (int j = 0; j < k; ++j) s -= A[std::size_t(k) * m + j] * A[std::size_t(k) * m + j];
    if (!(s > 0)) throw std::runtime_error("harmonic_fill: coarse membrane system is not positive definite");
    const double piv = std::sqrt(s);
    A[std::size_t(k) * m + k] = piv;
    for (int i = k + 1; i < m; ++i) {
      double t = A[std::size_t(i) * m + k];
      for (int j = 0; j < k; ++j) t -= A[std::size_t(i) * m + j] * A[std::size_t(k) * m + j];
      A[std::size_t(i) * m + k] = t / piv;
    }
  }
  L.chol = std::move(A);
}

void solve_coarsest(const Level& L, const std::vector<double>& b, std::vector<double>& x) {
  const int m = L.n_free;
  std::vector<double> t(m);
  const std::size_t n = std::size_t(L.H) * L.W;
  for (std::size_t i = 0; i < n; ++i)
    if (L.free[i]) t[L.index[i]] = b[i];
  for (int i = 0; i < m; ++i) {
    double s = t[i];
    for (int j = 0; j < i; ++j) s -= L.chol[std::size_t(i) * m + j] * t[j];
    t[i] = s / L.chol[std::size_t(i) * m + i];
  }
  for (int i = m - 1; i >= 0; --i) {
    double s = t[i];
    for (int j = i + 1; j < m; ++j) s -= L.chol[std::size_t(j) * m + i] * t[j];
    t[i] = s / L.chol[std::size_t(i) * m + i];
  }
  for (std::size_t i = 0; i < n; ++i) x[i] = L.free[i] ? t[L.index[i]] : 0.0;
}

// Symmetric V-cycle x = M⁻¹ b: forward Gauss–Seidel, coarse correction, backward Gauss–Seidel.
void vcycle(const std::vector<Level>& levels, std::size_t l, const std::vector<double>& b, std::vector<double>& x) {
  const Level& L = levels[l];
  if (l + 1 == levels.size()) {
    solve_coarsest(L, b, x);
    return;
  }
  const std::size_t n = std::size_t(L.H) * L.W;
  std::fill(x.begin(), x.end(), 0.0);
  gauss_seidel(L, b, x, true);
  std::vector<double> r(n);
  apply(L, x, r);
  for (std::size_t i = 0; i < n; ++i) r[i] = L.free[i] ? b[i] - r[i] : 0.0;
  const Level& C = levels[l + 1];
  std::vector<double> bc(std::size_t(C.H) * C.W, 0.0), xc(bc.size());
  for (int y = 0; y < L.H; ++y)
    for (int c = 0; c < L.W; ++c) bc[std::size_t(y / 2) * C.W + c / 2] += r[std::size_t(y) * L.W + c];
  vcycle(levels, l + 1, bc, xc);
  for (int y = 0; y < L.H; ++y)
    for (int c = 0; c < L.W; ++c) {
      const std::size_t i = std::size_t(y) * L.W + c;
      if (L.free[i]) x[i] += xc[std::size_t(y / 2) * C.W + c / 2];
    }
  gauss_seidel(L, b, x, false);
}

double dot(const std::vector<double>& a, const std::vector<double>& b) {
  double s = 0;
  for (std::size_t i = 0; i < a.size(); ++i) s += a[i] * b[i];
  return s;
}

}  // namespace

std::vector<double> solve_membrane(int H, int W, const std::vector<double>& wx, const std::vector<double>& wy,
                                   const std::vector<uint8_t>& fixed, const std::vector<double>& value,
                                   const HarmonicOptions& opt, HarmonicStats* stats) {
  const std::size_t n = std::size_t(H) * W;
  if (H <= 0 || W <= 0 || fixed.size() != n || value.size() != n || wx.size() != std::size_t(H) * (W - 1) ||
      wy.size() != std::size_t(H - 1) * W)
    throw std::invalid_argument("solve_membrane: array sizes do not match the " + std::to_string(H) + "x" +
                                std::to_string(W) + " grid");
  if (std::none_of(fixed.begin(), fixed.end(), [](uint8_t f) { return f != 0; }))
    throw std::invalid_argument("solve_membrane: no fixed (sparse) pixel");
  for (double w : wx)
    if (!(w > 0) || !std::isfinite(w)) throw std::invalid_argument("solve_membrane: edge weights must be positive");
  for (double w : wy)
    if (!(w > 0) || !std::isfinite(w)) throw std::invalid_argument("solve_membrane: edge weights must be positive");
  if (!(opt.tol > 0) || opt.max_iterations < 1)
    throw std::invalid_argument("solve_membrane: tol must be > 0 and max_iterations >= 1");
  std::vector<Level> levels(1);
  Level& L0 = levels[0];
  L0.H = H;
  L0.W = W;
  L0.free.resize(n);
  L0.d.assign(n, 0.0);
  L0.wx = wx;
  L0.wy = wy;
  std::vector<double> b(n, 0.0);
  for (std::size_t i = 0; i < n; ++i) L0.free[i] = !fixed[i];
  auto edge = [&](double we, std::size_t p, std::size_t q, double& slot) {
    if (L0.free[p]) L0.d[p] += we, b[p] += fixed[q] ? we * value[q] : 0.0;
    if (L0.free[q]) L0.d[q] += we, b[q] += fixed[p] ? we * value[p] : 0.0;
    if (!L0.free[p] || !L0.free[q]) slot = 0.0;
  };
  for (int y = 0; y < H; ++y)
    for (int x = 0; x + 1 < W; ++x) {
      const std::size_t p = std::size_t(y) * W + x;
      edge(wx[std::size_t(y) * (W - 1) + x], p, p + 1, L0.wx[std::size_t(y) * (W - 1) + x]);
    }
  for (int y = 0; y + 1 < H; ++y)
    for (int x = 0; x < W; ++x) {
      const std::size_t p = std::size_t(y) * W + x;
      edge(wy[p], p, p + W, L0.wy[p]);
    }
  while (std::size_t(levels.back().H) * levels.back().W > 256 && std::min(levels.back().H, levels.back().W) > 1)
    levels.push_back(coarsen(levels.back()));
  factor_coarsest(levels.back());

  // Preconditioned conjugate gradients on the free pixels, x0 = 0.
  std::vector<double> x(n, 0.0), r = b, z(n), p(n), q(n);
  const double bnorm = std::sqrt(dot(b, b));
  const double target = opt.tol * (bnorm > 0 ? bnorm : 1.0);
  HarmonicStats st;
  double rnorm = bnorm;
  if (rnorm > target) {
    vcycle(levels, 0, r, z);
    p = z;
    double rz = dot(r, z);
    for (int it = 1; it <= opt.max_iterations; ++it) {
      apply(levels[0], p, q);
      const double pq = dot(p, q);
      if (!(pq > 0)) break;
      const double alpha = rz / pq;
      for (std::size_t i = 0; i < n; ++i) {
        x[i] += alpha * p[i];
        r[i] -= alpha * q[i];
      }
      st.iterations = it;
      rnorm = std::sqrt(dot(r, r));
      if (rnorm <= target) break;
      vcycle(levels, 0, r, z);
      const double rz_new = dot(r, z);
      const double beta = rz_new / rz;
      rz = rz_new;
      for (std::size_t i = 0; i < n; ++i) p[i] = z[i] + beta * p[i];
    }
  }
  st.relative_residual = rnorm / (bnorm > 0 ? bnorm : 1.0);
  st.converged = rnorm <= target;
  if (stats) *stats = st;
  for (std::size_t i = 0; i < n; ++i) x[i] = fixed[i] ? value[i] : x[i];
  return x;
}
Tensor harmonic_fill(const Tensor& sparse, const HarmonicOptions& opt, HarmonicStats* stats) {
  check_teacher_inputs(sparse, Tensor(), Tensor(), "harmonic_fill", false);
  const int H = int(sparse.dim(0)), W = int(sparse.dim(1));
  const std::size_t n = std::size_t(H) * W;
  const float* z = sparse.data<float>();
  std::vector<uint8_t> fixed(n);
  std::vector<double> value(n, 0.0);
  for (std::size_t i = 0; i < n; ++i) {
    fixed[i] = z[i] > 0.f;
    if (fixed[i]) value[i] = z[i];
  }
  std::vector<double> wx(std::size_t(H) * (W - 1), 1.0), wy(std::size_t(H - 1) * W, 1.0);
  std::vector<double> u = solve_membrane(H, W, wx, wy, fixed, value, opt, stats);
  Tensor out = Tensor::empty({H, W});
  float* o = out.data<float>();
  for (std::size_t i = 0; i < n; ++i) o[i] = float(u[i]);
  return out;
}

Tensor harmonic_fill(const Tensor& sparse, const Tensor& image, const Tensor& K) {
  check_teacher_inputs(sparse, image, K, "harmonic_fill", false);
  return harmonic_fill(sparse, HarmonicOptions{});
}

}  // namespace mondi::teachers
