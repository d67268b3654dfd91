#include "kernels/photometric.h"

#include <xsimd/xsimd.hpp>

#include <algorithm>
#include <cmath>
#include <initializer_list>
#include <stdexcept>
#include <string>
#include <vector>

namespace mondi::kernels {
namespace {

template <class T> inline T sgn(T v) { return T((v > T(0)) - (v < T(0))); }

void check_positive(const char* what, std::initializer_list<int64_t> dims) {
  for (int64_t d : dims)
    if (d < 1) throw std::invalid_argument(std::string(what) + ": every dimension must be >= 1");
}

// Edge weight exp(−mean_ch |I(p) − I(q)|)·w(p) between the pixels at offsets p and q (in pixels).
template <class T>
inline T edge_weight(const T* img, int C, int64_t p, int64_t q, const T* w) {
  T acc = 0;
  for (int c = 0; c < C; ++c) acc += std::abs(img[p * C + c] - img[q * C + c]);
  T lam = std::exp(-(acc / T(C)));
  return w ? lam * w[p] : lam;
}

}  // namespace

// ---------------------------------------------------------------------------------------------------
// Colour residual.

void color_l1_forward(int64_t P, int C, const float* a, const float* b, float* c) {
  check_positive("color_l1_forward", {P, C});
  if (C == 3) {
#pragma omp parallel for schedule(static)
    for (int64_t p = 0; p < P; ++p) {
      const float* ap = a + 3 * p;
      const float* bp = b + 3 * p;
      c[p] = std::abs(ap[0] - bp[0]) + std::abs(ap[1] - bp[1]) + std::abs(ap[2] - bp[2]);
    }
    return;
  }
#pragma omp parallel for schedule(static)
  for (int64_t p = 0; p < P; ++p) {
    float acc = std::abs(a[p * C] - b[p * C]);
    for (int k = 1; k < C; ++k) acc += std::abs(a[p * C + k] - b[p * C + k]);
    c[p] = acc;
  }
}

void color_l1_backward(int64_t P, int C, const float* a, const float* b, const float* dc, float* da, float* db) {
  check_positive("color_l1_backward", {P, C});
#pragma omp parallel for schedule(static)
  for (int64_t p = 0; p < P; ++p) {
    const float g = dc[p];
    for (int k = 0; k < C; ++k) {
      const int64_t e = p * C + k;
      const float t = g * sgn(a[e] - b[e]);
      if (da) da[e] += t;
      if (db) db[e] -= t;
    }
  }
}

template <class T> void color_l1_forward_ref(int64_t P, int C, const T* a, const T* b, T* c) {
  check_positive("color_l1_forward_ref", {P, C});
  for (int64_t p = 0; p < P; ++p) {
    T acc = 0;
    for (int k = 0; k < C; ++k) acc += std::abs(a[p * C + k] - b[p * C + k]);
    c[p] = acc;
  }
}

template <class T>
void color_l1_backward_ref(int64_t P, int C, const T* a, const T* b, const T* dc, T* da, T* db) {
  check_positive("color_l1_backward_ref", {P, C});
  for (int64_t p = 0; p < P; ++p)
    for (int k = 0; k < C; ++k) {
      int64_t e = p * C + k;
      T g = dc[p] * sgn(a[e] - b[e]);
      if (da) da[e] += g;
      if (db) db[e] -= g;
    }
}

// ---------------------------------------------------------------------------------------------------
// Edge-aware smoothness.

namespace {

using fbatch = xsimd::batch<float, xsimd::default_arch>;
constexpr int kLanes = int(fbatch::size);
constexpr int kSmoothBand = 16;

// t[u] = k·λ(p_u)·sgn(d(p_u) − d(q_u)) (or λ·|d(p_u) − d(q_u)| when `abs_term`) for the n pixel pairs
// p_u = p0 + u, q_u = p_u + dq: λ = exp(−mean_ch |I(p) − I(q)|)·w(p). Vectorised exp over the row.
void edge_row(const float* d, const float* img, const float* w, int C, int64_t p0, int64_t dq, int n, float k,
              bool abs_term, float* e, float* t) {
  for (int u = 0; u < n; ++u) {
    const float* a = img + (p0 + u) * C;
    const float* b = img + (p0 + u + dq) * C;
    float acc = std::abs(a[0] - b[0]);
    for (int c = 1; c < C; ++c) acc += std::abs(a[c] - b[c]);
    e[u] = acc;
  }
  const float invc = 1.0f / float(C);
  int u = 0;
  for (; u + kLanes <= n; u += kLanes) {
    fbatch lam = xsimd::exp(-(fbatch::load_unaligned(e + u) * fbatch(invc)));
    if (w) lam = lam * fbatch::load_unaligned(w + p0 + u);
    fbatch dp = fbatch::load_unaligned(d + p0 + u), dqv = fbatch::load_unaligned(d + p0 + u + dq);
    fbatch diff = dp - dqv;
    fbatch f = abs_term ? xsimd::abs(diff)
                        : xsimd::select(diff > fbatch(0.0f), fbatch(1.0f), fbatch(0.0f)) -
                              xsimd::select(diff < fbatch(0.0f), fbatch(1.0f), fbatch(0.0f));
    (fbatch(k) * lam * f).store_unaligned(t + u);
  }
  for (; u < n; ++u) {
    float lam = std::exp(-(e[u] * invc));
    if (w) lam = lam * w[p0 + u];
    const float diff = d[p0 + u] - d[p0 + u + dq];
    const float f = abs_term ? std::abs(diff) : sgn(diff);
    t[u] = k * lam * f;
  }
}

}  // namespace

double smoothness_forward(int N, int H, int W, int C, const float* d, const float* img, const float* w) {
  check_positive("smoothness_forward", {N, H, W, C});
  const int64_t rows = int64_t(N) * H;
  std::vector<double> sx(rows, 0.0), sy(rows, 0.0);
#pragma omp parallel
  {
    std::vector<float> e(W), t(W);
#pragma omp for schedule(static)
    for (int64_t r = 0; r < rows; ++r) {
      const int v = int(r % H);
      const int64_t base = r * W;
      double ax = 0, ay = 0;
      if (W > 1) {
        edge_row(d, img, w, C, base, 1, W - 1, 1.0f, true, e.data(), t.data());
        for (int u = 0; u + 1 < W; ++u) ax += double(t[u]);
      }
      if (v + 1 < H) {
        edge_row(d, img, w, C, base, W, W, 1.0f, true, e.data(), t.data());
        for (int u = 0; u < W; ++u) ay += double(t[u]);
      }
      sx[r] = ax, sy[r] = ay;
    }
  }
  double tx = 0, ty = 0;
  for (int64_t r = 0; r < rows; ++r) tx += sx[r], ty += sy[r];
  double loss = 0;
  if (W > 1) loss += tx / (double(N) * H * (W - 1));
  if (H > 1) loss += ty / (double(N) * (H - 1) * W);
  return loss;
}

void smoothness_backward(int N, int H, int W, int C, const float* d, const float* img, const float* w, double g,
                         float* dd) {
  check_positive("smoothness_backward", {N, H, W, C});
  if (!dd) return;
  const float kx = W > 1 ? float(g / (double(N) * H * (W - 1))) : 0.0f;
  const float ky = H > 1 ? float(g / (double(N) * (H - 1) * W)) : 0.0f;
  const int bands = (H + kSmoothBand - 1) / kSmoothBand;
  const int64_t units = int64_t(N) * bands;
#pragma omp parallel
  {
    // t(p) = k·λ(p)·sgn(∂d(p)) for the differences starting at row v (tx, ty) and at row v − 1 (ty_up).
    std::vector<float> e(W), tx(W, 0.0f), ty(W, 0.0f), ty_up(W, 0.0f);
#pragma omp for schedule(static)
    for (int64_t unit = 0; unit < units; ++unit) {
      const int n = int(unit / bands), r0 = int(unit % bands) * kSmoothBand, r1 = std::min(H, r0 + kSmoothBand);
      const int64_t img0 = int64_t(n) * H * W;
      if (r0 >= 1)
        edge_row(d, img, w, C, img0 + int64_t(r0 - 1) * W, W, W, ky, false, e.data(), ty_up.data());
      else
        std::fill(ty_up.begin(), ty_up.end(), 0.0f);
      for (int v = r0; v < r1; ++v) {
        const int64_t base = img0 + int64_t(v) * W;
        if (W > 1) edge_row(d, img, w, C, base, 1, W - 1, kx, false, e.data(), tx.data());
        if (v + 1 < H)
          edge_row(d, img, w, C, base, W, W, ky, false, e.data(), ty.data());
        else
          std::fill(ty.begin(), ty.end(), 0.0f);
        for (int u = 0; u < W; ++u) {
          float acc = u + 1 < W ? tx[u] : 0.0f;
          if (u >= 1) acc -= tx[u - 1];
          acc += ty[u];
          acc -= ty_up[u];
          dd[base + u] += acc;
        }
        std::swap(ty, ty_up);
      }
    }
  }
}

template <class T> T smoothness_forward_ref(int N, int H, int W, int C, const T* d, const T* img, const T* w) {
  check_positive("smoothness_forward_ref", {N, H, W, C});
  T tx = 0, ty = 0;
  for (int n = 0; n < N; ++n)
    for (int v = 0; v < H; ++v)
      for (int u = 0; u < W; ++u) {
        const int64_t p = (int64_t(n) * H + v) * W + u;
        if (u + 1 < W) tx += edge_weight(img, C, p, p + 1, w) * std::abs(d[p] - d[p + 1]);
        if (v + 1 < H) ty += edge_weight(img, C, p, p + W, w) * std::abs(d[p] - d[p + W]);
      }
  T loss = 0;
  if (W > 1) loss += tx / (T(N) * T(H) * T(W - 1));
  if (H > 1) loss += ty / (T(N) * T(H - 1) * T(W));
  return loss;
}

template <class T>
void smoothness_backward_ref(int N, int H, int W, int C, const T* d, const T* img, const T* w, T g, T* dd) {
  check_positive("smoothness_backward_ref", {N, H, W, C});
  if (!dd) return;
  for (int n = 0; n < N; ++n)
    for (int v = 0; v < H; ++v)
      for (int u = 0; u < W; ++u) {
        const int64_t p = (int64_t(n) * H + v) * W + u;
        if (u + 1 < W) {
          T t = g / (T(N) * T(H) * T(W - 1)) * edge_weight(img, C, p, p + 1, w) * sgn(d[p] - d[p + 1]);
          dd[p] += t;
          dd[p + 1] -= t;
        }
        if (v + 1 < H) {
          T t = g / (T(N) * T(H - 1) * T(W)) * edge_weight(img, C, p, p + W, w) * sgn(d[p] - d[p + W]);
          dd[p] += t;
          dd[p + W] -= t;
        }
      }
}

// ---------------------------------------------------------------------------------------------------
// Sparse-depth (weight-normalised) L1.

namespace {
// Per image: Σ v|d − z| and Σ v, accumulated in double in index order.
void sparse_sums(int N, int64_t HW, const float* d, const float* z, const float* v, std::vector<double>& num,
                 std::vector<double>& den) {
  num.assign(N, 0.0);
  den.assign(N, 0.0);
#pragma omp parallel for schedule(static)
  for (int n = 0; n < N; ++n) {
    double a = 0, b = 0;
    const int64_t o = int64_t(n) * HW;
    for (int64_t p = 0; p < HW; ++p) {
      a += double(v[o + p]) * std::abs(double(d[o + p]) - double(z[o + p]));
      b += double(v[o + p]);
    }
    num[n] = a, den[n] = b;
  }
}
}  // namespace

double sparse_l1_forward(int N, int64_t HW, const float* d, const float* z, const float* v) {
  check_positive("sparse_l1_forward", {N, HW});
  std::vector<double> num, den;
  sparse_sums(N, HW, d, z, v, num, den);
  double loss = 0;
  for (int n = 0; n < N; ++n)
    if (den[n] != 0.0) loss += num[n] / den[n];
  return loss / N;
}

void sparse_l1_backward(int N, int64_t HW, const float* d, const float* z, const float* v, double g, float* dd) {
  check_positive("sparse_l1_backward", {N, HW});
  if (!dd) return;
  std::vector<double> num, den;
  sparse_sums(N, HW, d, z, v, num, den);
  for (int n = 0; n < N; ++n) {
    if (den[n] == 0.0) continue;
    const float k = float(g / (double(N) * den[n]));
    const int64_t o = int64_t(n) * HW;
#pragma omp parallel for schedule(static)
    for (int64_t p = 0; p < HW; ++p) dd[o + p] += k * v[o + p] * sgn(d[o + p] - z[o + p]);
  }
}

template <class T> T sparse_l1_forward_ref(int N, int64_t HW, const T* d, const T* z, const T* v) {
  check_positive("sparse_l1_forward_ref", {N, HW});
  T loss = 0;
  for (int n = 0; n < N; ++n) {
    T a = 0, b = 0;
    for (int64_t p = 0; p < HW; ++p) {
      const int64_t i = int64_t(n) * HW + p;
      a += v[i] * std::abs(d[i] - z[i]);
      b += v[i];
    }
    if (b != T(0)) loss += a / b;
  }
  return loss / T(N);
}

template <class T> void sparse_l1_backward_ref(int N, int64_t HW, const T* d, const T* z, const T* v, T g, T* dd) {
  check_positive("sparse_l1_backward_ref", {N, HW});
  if (!dd) return;
  for (int n = 0; n < N; ++n) {
    T b = 0;
    for (int64_t p = 0; p < HW; ++p) b += v[int64_t(n) * HW + p];
    if (b == T(0)) continue;
    for (int64_t p = 0; p < HW; ++p) {
      const int64_t i = int64_t(n) * HW + p;
      dd[i] += g * v[i] * sgn(d[i] - z[i]) / (T(N) * b);
    }
  }
}

#define MONDI_PHOTOMETRIC_INSTANTIATE(T)                                                                     \
  template void color_l1_forward_ref<T>(int64_t, int, const T*, const T*, T*);                              \
  template void color_l1_backward_ref<T>(int64_t, int, const T*, const T*, const T*, T*, T*);               \
  template T smoothness_forward_ref<T>(int, int, int, int, const T*, const T*, const T*);                   \
  template void smoothness_backward_ref<T>(int, int, int, int, const T*, const T*, const T*, T, T*);        \
  template T sparse_l1_forward_ref<T>(int, int64_t, const T*, const T*, const T*);                          \
  template void sparse_l1_backward_ref<T>(int, int64_t, const T*, const T*, const T*, T, T*);
MONDI_PHOTOMETRIC_INSTANTIATE(float)
MONDI_PHOTOMETRIC_INSTANTIATE(double)
#undef MONDI_PHOTOMETRIC_INSTANTIATE

}  // namespace mondi::kernels
