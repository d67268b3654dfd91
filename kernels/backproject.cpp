#include "kernels/backproject.h"

#include <cmath>
#include <stdexcept>
#include <string>

namespace mondi::kernels {

void invert3x3(const double* K, double* Kinv, const char* what) {
  const double a = K[0], b = K[1], c = K[2], d = K[3], e = K[4], f = K[5], g = K[6], h = K[7], i = K[8];
  const double A = e * i - f * h, B = f * g - d * i, C = d * h - e * g;
  const double det = a * A + b * B + c * C;
  const double scale = std::fabs(a) + std::fabs(e) + std::fabs(i);
  if (!(std::fabs(det) > 1e-12 * scale * scale * scale) || !std::isfinite(det)) {
    std::string msg = what;
    msg += ": intrinsics matrix is singular or not finite";
    throw std::invalid_argument(msg);
  }
  Kinv[0] = A / det, Kinv[1] = (c * h - b * i) / det, Kinv[2] = (b * f - c * e) / det;
  Kinv[3] = B / det, Kinv[4] = (a * i - c * g) / det, Kinv[5] = (c * d - a * f) / det;
  Kinv[6] = C / det, Kinv[7] = (b * g - a * h) / det, Kinv[8] = (a * e - b * d) / det;
}

IntrinsicsScale intrinsics_scale(int level, int H, int W, int h_l, int w_l, int h_1, int w_1, bool reference_bug) {
  if (H <= 0 || W <= 0 || h_l <= 0 || w_l <= 0 || level < 0)
    throw std::invalid_argument("intrinsics_scale: sizes must be positive and level >= 0");
  if (!reference_bug) return {double(w_l) / W, double(h_l) / H};
  if (level == 0) return {1.0, 1.0};
  if (h_1 <= 0 || w_1 <= 0) throw std::invalid_argument("intrinsics_scale: level-1 size must be positive");
  return {double(w_1) / W, double(h_1) / H};
}

template <class T> void scale_intrinsics(int N, const T* K, IntrinsicsScale s, T* K_out) {
  for (int n = 0; n < N; ++n) {
    const T* k = K + 9 * n;
    T* o = K_out + 9 * n;
    T m[9];
    for (int j = 0; j < 9; ++j) m[j] = k[j];
    const T sx = T(s.sx), sy = T(s.sy);
    m[0] *= sx, m[2] *= sx;
    m[4] *= sy, m[5] *= sy;
    for (int j = 0; j < 9; ++j) o[j] = m[j];
  }
}

namespace {

void inverse_of(const float* K, int n, double* Kinv) {
  double k[9];
  for (int j = 0; j < 9; ++j) k[j] = double(K[9 * n + j]);
  const std::string what = "camera coordinates of sample " + std::to_string(n);
  invert3x3(k, Kinv, what.c_str());
}
void inverse_of(const double* K, int n, double* Kinv) {
  const std::string what = "camera coordinates of sample " + std::to_string(n);
  invert3x3(K + 9 * n, Kinv, what.c_str());
}

// X_c(u, v) = (K⁻¹[c][0]·u + K⁻¹[c][1]·v) + K⁻¹[c][2], evaluated in double and rounded once to T.
template <class T> inline T coord(const double* Ki, int c, int u, int v) {
  return T((Ki[3 * c] * double(u) + Ki[3 * c + 1] * double(v)) + Ki[3 * c + 2]);
}

template <class T> inline void coords_row(const double* Ki, int w, int v, T* X) {
  for (int u = 0; u < w; ++u)
    for (int c = 0; c < 3; ++c) X[3 * u + c] = coord<T>(Ki, c, u, v);
}

}  // namespace

template <class T> void camera_coords_ref(int N, int h, int w, const T* K, T* X) {
  for (int n = 0; n < N; ++n) {
    double Ki[9];
    inverse_of(K, n, Ki);
    for (int v = 0; v < h; ++v) coords_row(Ki, w, v, X + (int64_t(n) * h + v) * w * 3);
  }
}

template <class T> void backproject_ref(int N, int h, int w, const T* K, const T* z, T* xyz) {
  camera_coords_ref(N, h, w, K, xyz);
  const int64_t P = int64_t(N) * h * w;
  for (int64_t p = 0; p < P; ++p)
    for (int c = 0; c < 3; ++c) xyz[3 * p + c] = xyz[3 * p + c] * z[p];
}

template <class T> void backproject_backward_ref(int N, int h, int w, const T* K, const T* dxyz, T* dz) {
  for (int n = 0; n < N; ++n) {
    double Ki[9];
    inverse_of(K, n, Ki);
    for (int v = 0; v < h; ++v)
      for (int u = 0; u < w; ++u) {
        T X[3];
        for (int c = 0; c < 3; ++c) X[c] = coord<T>(Ki, c, u, v);
        const int64_t p = (int64_t(n) * h + v) * w + u;
        dz[p] += X[0] * dxyz[3 * p] + X[1] * dxyz[3 * p + 1] + X[2] * dxyz[3 * p + 2];
      }
  }
}

// Fast kernels: the same arithmetic, one (sample, row) per work item; memory bound.
namespace {

template <class Body> void for_each_row(int N, int h, int w, const float* K, Body body) {
  if (N <= 0 || h <= 0 || w <= 0) return;
  double Kinv[9 * 64];
  const int chunk = 64;
  for (int n0 = 0; n0 < N; n0 += chunk) {
    const int nn = N - n0 < chunk ? N - n0 : chunk;
    for (int n = 0; n < nn; ++n) inverse_of(K, n0 + n, Kinv + 9 * n);
    const int64_t rows = int64_t(nn) * h;
#pragma omp parallel for schedule(static)
    for (int64_t r = 0; r < rows; ++r) {
      const int n = int(r / h), v = int(r % h);
      body(Kinv + 9 * n, n0 + n, v);
    }
  }
}

}  // namespace

void camera_coords(int N, int h, int w, const float* K, float* X) {
  for_each_row(N, h, w, K,
               [&](const double* Ki, int n, int v) { coords_row(Ki, w, v, X + (int64_t(n) * h + v) * w * 3); });
}

void backproject(int N, int h, int w, const float* K, const float* z, float* xyz) {
  for_each_row(N, h, w, K, [&](const double* Ki, int n, int v) {
    const int64_t p0 = (int64_t(n) * h + v) * w;
    float* o = xyz + 3 * p0;
    coords_row(Ki, w, v, o);
    const float* zr = z + p0;
    for (int u = 0; u < w; ++u)
      for (int c = 0; c < 3; ++c) o[3 * u + c] = o[3 * u + c] * zr[u];
  });
}

void backproject_backward(int N, int h, int w, const float* K, const float* dxyz, float* dz) {
  for_each_row(N, h, w, K, [&](const double* Ki, int n, int v) {
    const int64_t p0 = (int64_t(n) * h + v) * w;
    const float* g = dxyz + 3 * p0;
    float* d = dz + p0;
    for (int u = 0; u < w; ++u) {
      const float X0 = coord<float>(Ki, 0, u, v), X1 = coord<float>(Ki, 1, u, v), X2 = coord<float>(Ki, 2, u, v);
      d[u] += X0 * g[3 * u] + X1 * g[3 * u + 1] + X2 * g[3 * u + 2];
    }
  });
}

#define MONDI_INSTANTIATE(T)                                                                  \
  template void scale_intrinsics<T>(int, const T*, IntrinsicsScale, T*);                     \
  template void camera_coords_ref<T>(int, int, int, const T*, T*);                            \
  template void backproject_ref<T>(int, int, int, const T*, const T*, T*);                    \
  template void backproject_backward_ref<T>(int, int, int, const T*, const T*, T*);
MONDI_INSTANTIATE(float)
MONDI_INSTANTIATE(double)
#undef MONDI_INSTANTIATE

}  // namespace mondi::kernels
