#include "kernels/photometric.h"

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
  const int64_t E = P * C;
  const int64_t chunk = 4096 * int64_t(C);  // element blocks that are whole pixels
  const int64_t blocks = (E + chunk - 1) / chunk;
#pragma omp parallel for schedule(static)
  for (int64_t k = 0; k < blocks; ++k) {
    const int64_t e0 = k * chunk, e1 = std::min(E, e0 + chunk);
    for (int64_t e = e0; e < e1; ++e) {
      float g = dc[e / C] * sgn(a[e] - b[e]);
      if (da) da[e] += g;
      if (db) db[e] -= g;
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

double smoothness_forward(int N, int H, int W, int C, const float* d, const float* img, const float* w) {
  check_positive("smoothness_forward", {N, H, W, C});
  const int64_t rows = int64_t(N) * H;
  std::vector<double> sx(rows, 0.0), sy(rows, 0.0);
#pragma omp parallel for schedule(static)
  for (int64_t r = 0; r < rows; ++r) {
    const int v = int(r % H);
    const int64_t base = r * W;
    double ax = 0, ay = 0;
    for (int u = 0; u + 1 < W; ++u) {
      const int64_t p = base + u;
      ax += double(edge_weight(img, C, p, p + 1, w) * std::abs(d[p] - d[p + 1]));
    }
    if (v + 1 < H)
      for (int u = 0; u < W; ++u) {
        const int64_t p = base + u;
        ay += double(edge_weight(img, C, p, p + W, w) * std::abs(d[p] - d[p + W]));
      }
    sx[r] = ax, sy[r] = ay;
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
  const int64_t rows = int64_t(N) * H;
#pragma omp parallel
  {
    std::vector<float> tx(W), ty_up(W), ty(W);
#pragma omp for schedule(static)
    for (int64_t r = 0; r < rows; ++r) {
      const int v = int(r % H);
      const int64_t base = r * W;
      // t(p) = k·λ(p)·sgn(∂d(p)) for the differences starting at this row (tx, ty) and the row above (ty_up).
      for (int u = 0; u + 1 < W; ++u) {
        const int64_t p = base + u;
        tx[u] = kx * edge_weight(img, C, p, p + 1, w) * sgn(d[p] - d[p + 1]);
      }
      for (int u = 0; u < W; ++u) {
        const int64_t p = base + u;
        ty[u] = v + 1 < H ? ky * edge_weight(img, C, p, p + W, w) * sgn(d[p] - d[p + W]) : 0.0f;
        ty_up[u] = v >= 1 ? ky * edge_weight(img, C, p - W, p, w) * sgn(d[p - W] - d[p]) : 0.0f;
      }
      for (int u = 0; u < W; ++u) {
        float acc = u + 1 < W ? tx[u] : 0.0f;
        if (u >= 1) acc -= tx[u - 1];
        acc += ty[u];
        acc -= ty_up[u];
        dd[base + u] += acc;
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
