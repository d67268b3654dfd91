#include "model/teachers/harmonic_fill.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "model/teachers/teacher.h"

namespace mondi::teachers {

namespace {

struct Grid {
  int H, W;
  const std::vector<double>& wx;
  const std::vector<double>& wy;
  const std::vector<uint8_t>& fixed;
  double wl(int y, int x) const { return x > 0 ? wx[std::size_t(y) * (W - 1) + x - 1] : 0.0; }
  double wr(int y, int x) const { return x < W - 1 ? wx[std::size_t(y) * (W - 1) + x] : 0.0; }
  double wu(int y, int x) const { return y > 0 ? wy[std::size_t(y - 1) * W + x] : 0.0; }
  double wd(int y, int x) const { return y < H - 1 ? wy[std::size_t(y) * W + x] : 0.0; }
};

// y = A x on the free pixels (x is zero at fixed pixels; y is set to zero there).
void apply_A(const Grid& g, const std::vector<double>& x, std::vector<double>& out) {
  const int H = g.H, W = g.W;
  for (int yy = 0; yy < H; ++yy)
    for (int xx = 0; xx < W; ++xx) {
      std::size_t i = std::size_t(yy) * W + xx;
      if (g.fixed[i]) {
        out[i] = 0;
        continue;
      }
      double wl = g.wl(yy, xx), wr = g.wr(yy, xx), wu = g.wu(yy, xx), wd = g.wd(yy, xx);
      double s = (wl + wr + wu + wd) * x[i];
      if (xx > 0) s -= wl * x[i - 1];
      if (xx < W - 1) s -= wr * x[i + 1];
      if (yy > 0) s -= wu * x[i - W];
      if (yy < H - 1) s -= wd * x[i + W];
      out[i] = s;
    }
}

double dot(int H, int W, const std::vector<double>& a, const std::vector<double>& b) {
  std::vector<double> rows(H);
  for (int y = 0; y < H; ++y) {
    double s = 0;
    for (int x = 0; x < W; ++x) s += a[std::size_t(y) * W + x] * b[std::size_t(y) * W + x];
    rows[y] = s;
  }
  double s = 0;
  for (double r : rows) s += r;
  return s;
}

// PCG on the free pixels from the initial guess u (values at fixed pixels are the Dirichlet data).
HarmonicStats pcg(const Grid& g, const std::vector<double>& value, std::vector<double>& u, const HarmonicOptions& opt) {
  const int H = g.H, W = g.W;
  const std::size_t n = std::size_t(H) * W;
  std::vector<double> b(n, 0.0), diag(n, 1.0), x(n, 0.0), r(n), z(n), p(n), q(n);
  for (int yy = 0; yy < H; ++yy)
    for (int xx = 0; xx < W; ++xx) {
      std::size_t i = std::size_t(yy) * W + xx;
      if (g.fixed[i]) continue;
      double wl = g.wl(yy, xx), wr = g.wr(yy, xx), wu = g.wu(yy, xx), wd = g.wd(yy, xx);
      diag[i] = wl + wr + wu + wd;
      double s = 0;
      if (xx > 0 && g.fixed[i - 1]) s += wl * value[i - 1];
      if (xx < W - 1 && g.fixed[i + 1]) s += wr * value[i + 1];
      if (yy > 0 && g.fixed[i - W]) s += wu * value[i - W];
      if (yy < H - 1 && g.fixed[i + W]) s += wd * value[i + W];
      b[i] = s;
      x[i] = u[i];
    }
  const double bnorm = std::sqrt(dot(H, W, b, b));
  HarmonicStats st;
  apply_A(g, x, q);
  for (std::size_t i = 0; i < n; ++i) r[i] = g.fixed[i] ? 0.0 : b[i] - q[i];
  double rnorm = std::sqrt(dot(H, W, r, r));
  const double target = opt.tol * (bnorm > 0 ? bnorm : 1.0);
  if (rnorm > target) {
    for (std::size_t i = 0; i < n; ++i) p[i] = z[i] = r[i] / diag[i];
    double rz = dot(H, W, r, z);
    for (int it = 1; it <= opt.max_iterations; ++it) {
      apply_A(g, p, q);
      double pq = dot(H, W, p, q);
      if (!(pq > 0)) break;
      double alpha = rz / pq;
      for (std::size_t i = 0; i < n; ++i) {
        x[i] += alpha * p[i];
        r[i] -= alpha * q[i];
      }
      st.iterations = it;
      rnorm = std::sqrt(dot(H, W, r, r));
      if (rnorm <= target) break;
      for (std::size_t i = 0; i < n; ++i) z[i] = r[i] / diag[i];
      double rz_new = dot(H, W, r, z);
      double beta = rz_new / rz;
      rz = rz_new;
      for (std::size_t i = 0; i < n; ++i) p[i] = z[i] + beta * p[i];
    }
  }
  st.relative_residual = rnorm / (bnorm > 0 ? bnorm : 1.0);
  st.converged = rnorm <= target;
  for (std::size_t i = 0; i < n; ++i) u[i] = g.fixed[i] ? value[i] : x[i];
  return st;
}

std::vector<double> solve_level(int H, int W, const std::vector<double>& wx, const std::vector<double>& wy,
                                const std::vector<uint8_t>& fixed, const std::vector<double>& value,
                                const HarmonicOptions& opt, HarmonicStats* stats) {
  const std::size_t n = std::size_t(H) * W;
  std::vector<double> u(n, 0.0);
  if (std::min(H, W) > 16) {
    const int h = (H + 1) / 2, w = (W + 1) / 2;
    std::vector<double> cwx(std::size_t(h) * (w - 1), 0.0), cwy(std::size_t(h - 1) * w, 0.0), cval(std::size_t(h) * w, 0.0);
    std::vector<uint8_t> cfix(std::size_t(h) * w, 0);
    std::vector<int> cnt(std::size_t(h) * w, 0);
    for (int y = 0; y < H; ++y)
      for (int x = 0; x < W; ++x) {
        std::size_t i = std::size_t(y) * W + x, c = std::size_t(y / 2) * w + x / 2;
        if (fixed[i]) {
          cval[c] += value[i];
          ++cnt[c];
        }
      }
    for (std::size_t c = 0; c < cval.size(); ++c)
      if (cnt[c]) {
        cfix[c] = 1;
        cval[c] /= cnt[c];
      }
    // A coarse edge averages the fine edges that cross the same block boundary.
    for (int Y = 0; Y < h; ++Y)
      for (int X = 0; X + 1 < w; ++X) {
        double s = 0;
        int k = 0;
        for (int y = 2 * Y; y < std::min(H, 2 * Y + 2); ++y, ++k) s += wx[std::size_t(y) * (W - 1) + 2 * X + 1];
        cwx[std::size_t(Y) * (w - 1) + X] = s / k;
      }
    for (int Y = 0; Y + 1 < h; ++Y)
      for (int X = 0; X < w; ++X) {
        double s = 0;
        int k = 0;
        for (int x = 2 * X; x < std::min(W, 2 * X + 2); ++x, ++k) s += wy[std::size_t(2 * Y + 1) * W + x];
        cwy[std::size_t(Y) * w + X] = s / k;
      }
    std::vector<double> cu = solve_level(h, w, cwx, cwy, cfix, cval, opt, nullptr);
    for (int y = 0; y < H; ++y) {
      double fy = std::clamp((y + 0.5) / 2 - 0.5, 0.0, double(h - 1));
      int y0 = int(fy), y1 = std::min(y0 + 1, h - 1);
      double ty = fy - y0;
      for (int x = 0; x < W; ++x) {
        double fx = std::clamp((x + 0.5) / 2 - 0.5, 0.0, double(w - 1));
        int x0 = int(fx), x1 = std::min(x0 + 1, w - 1);
        double tx = fx - x0;
        auto c = [&](int yy, int xx) { return cu[std::size_t(yy) * w + xx]; };
        u[std::size_t(y) * W + x] = (1 - ty) * ((1 - tx) * c(y0, x0) + tx * c(y0, x1)) + ty * ((1 - tx) * c(y1, x0) + tx * c(y1, x1));
      }
    }
  } else {
    double s = 0;
    int k = 0;
    for (std::size_t i = 0; i < n; ++i)
      if (fixed[i]) {
        s += value[i];
        ++k;
      }
    std::fill(u.begin(), u.end(), s / k);
  }
  Grid g{H, W, wx, wy, fixed};
  HarmonicStats st = pcg(g, value, u, opt);
  if (stats) *stats = st;
  return u;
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
  return solve_level(H, W, wx, wy, fixed, value, opt, stats);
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
