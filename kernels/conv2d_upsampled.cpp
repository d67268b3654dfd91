#include "kernels/conv2d_upsampled.h"

#include <cstring>

namespace mondi::kernels {

namespace {
// R(a, t) = {first, first + 1, ..., first + count − 1}: the 3×3 taps that phase a's tap t sums.
constexpr int kFirst[2][2] = {{0, 1}, {0, 2}};
constexpr int kCount[2][2] = {{1, 2}, {2, 1}};
}  // namespace

template <class T>
void upsampled_phase_weights(int Cin, int Cout, const T* w, T* wp) {
  const long len = long(Cin) * Cout;
  for (int a = 0; a < 2; ++a)
    for (int b = 0; b < 2; ++b)
      for (int ty = 0; ty < 2; ++ty)
        for (int tx = 0; tx < 2; ++tx) {
          T* d = wp + long(((2 * a + b) * 2 + ty) * 2 + tx) * len;
          const int ky0 = kFirst[a][ty], nky = kCount[a][ty], kx0 = kFirst[b][tx], nkx = kCount[b][tx];
#pragma omp parallel for schedule(static) if (len > 65536)
          for (long e = 0; e < len; ++e) {
            T s = 0;
            for (int ky = ky0; ky < ky0 + nky; ++ky)
              for (int kx = kx0; kx < kx0 + nkx; ++kx) s += w[long(ky * 3 + kx) * len + e];
            d[e] = s;
          }
        }
}

template <class T>
void upsampled_phase_weights_adjoint(int Cin, int Cout, const T* dwp, T* dw) {
  const long len = long(Cin) * Cout;
#pragma omp parallel for schedule(static) if (len > 65536)
  for (long e = 0; e < len; ++e)
    for (int a = 0; a < 2; ++a)
      for (int b = 0; b < 2; ++b)
        for (int ty = 0; ty < 2; ++ty)
          for (int tx = 0; tx < 2; ++tx) {
            const T g = dwp[long(((2 * a + b) * 2 + ty) * 2 + tx) * len + e];
            for (int ky = kFirst[a][ty]; ky < kFirst[a][ty] + kCount[a][ty]; ++ky)
              for (int kx = kFirst[b][tx]; kx < kFirst[b][tx] + kCount[b][tx]; ++kx) dw[long(ky * 3 + kx) * len + e] += g;
          }
}

template <class T>
void upsampled_phase_scatter(int N, int h, int w, int C, int a, int b, const T* yp, T* y) {
  const long W2 = 2L * w, Wp = w + 1;
#pragma omp parallel for collapse(2) schedule(static)
  for (int n = 0; n < N; ++n)
    for (int i = 0; i < h; ++i) {
      const T* s = yp + ((long(n) * (h + 1) + i + a) * Wp + b) * C;
      T* d = y + ((long(n) * 2 * h + 2 * i + a) * W2 + b) * C;
      for (int j = 0; j < w; ++j) std::memcpy(d + 2L * j * C, s + long(j) * C, sizeof(T) * size_t(C));
    }
}

template <class T>
void upsampled_phase_gather(int N, int h, int w, int C, int a, int b, const T* dy, T* dyp) {
  const long W2 = 2L * w, Wp = w + 1;
#pragma omp parallel for collapse(2) schedule(static)
  for (int n = 0; n < N; ++n)
    for (int oy = 0; oy <= h; ++oy) {
      T* d = dyp + (long(n) * (h + 1) + oy) * Wp * C;
      const int i = oy - a;
      if (i < 0 || i >= h) {
        std::memset(d, 0, sizeof(T) * size_t(Wp * C));
        continue;
      }
      const T* s = dy + ((long(n) * 2 * h + 2 * i + a) * W2 + b) * C;
      // Phase column j sits at column j + b of the 2×2 convolution's output; the other end column is 0.
      std::memset(d + (b ? 0 : long(w) * C), 0, sizeof(T) * size_t(C));
      for (int j = 0; j < w; ++j) std::memcpy(d + (long(j) + b) * C, s + 2L * j * C, sizeof(T) * size_t(C));
    }
}

#define MONDI_UPSAMPLED(T)                                                                         \
  template void upsampled_phase_weights<T>(int, int, const T*, T*);                               \
  template void upsampled_phase_weights_adjoint<T>(int, int, const T*, T*);                       \
  template void upsampled_phase_scatter<T>(int, int, int, int, int, int, const T*, T*);           \
  template void upsampled_phase_gather<T>(int, int, int, int, int, int, const T*, T*);
MONDI_UPSAMPLED(float)
MONDI_UPSAMPLED(double)
#undef MONDI_UPSAMPLED

}  // namespace mondi::kernels
