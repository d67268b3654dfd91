#include "kernels/conv2d_upsampled.h"

#include <cstring>

namespace mondi::kernels {

namespace {
// R(a, t) = {first, first + 1, ..., first + count − 1}: the 3×3 taps that phase a's tap t sums.
constexpr int kFirst[2][2] = {{0, 1}, {0, 2}};
constexpr int kCount[2][2] = {{1, 2}, {2, 1}};
}  // namespace

template <class T>
void upsampled_stacked_weights(int Cin, int Cout, const T* w, T* ws) {
  const long len = long(Cin) * Cout;
#pragma omp parallel for schedule(static) if (len > 65536)
  for (int ci = 0; ci < Cin; ++ci)
    for (int ty = 0; ty < 2; ++ty)
      for (int tx = 0; tx < 2; ++tx)
        for (int a = 0; a < 2; ++a)
          for (int b = 0; b < 2; ++b) {
            T* d = ws + (long(ty * 2 + tx) * Cin + ci) * 4 * Cout + (2 * a + b) * Cout;
            const int ky0 = kFirst[a][ty], nky = kCount[a][ty], kx0 = kFirst[b][tx], nkx = kCount[b][tx];
            for (int co = 0; co < Cout; ++co) {
              T s = 0;
              for (int ky = ky0; ky < ky0 + nky; ++ky)
                for (int kx = kx0; kx < kx0 + nkx; ++kx) s += w[long(ky * 3 + kx) * len + long(ci) * Cout + co];
              d[co] = s;
            }
          }
}

template <class T>
void upsampled_stacked_weights_adjoint(int Cin, int Cout, const T* dws, T* dw) {
  const long len = long(Cin) * Cout;
#pragma omp parallel for schedule(static) if (len > 65536)
  for (int ci = 0; ci < Cin; ++ci)
    for (int ty = 0; ty < 2; ++ty)
      for (int tx = 0; tx < 2; ++tx)
        for (int a = 0; a < 2; ++a)
          for (int b = 0; b < 2; ++b) {
            const T* g = dws + (long(ty * 2 + tx) * Cin + ci) * 4 * Cout + (2 * a + b) * Cout;
            for (int ky = kFirst[a][ty]; ky < kFirst[a][ty] + kCount[a][ty]; ++ky)
              for (int kx = kFirst[b][tx]; kx < kFirst[b][tx] + kCount[b][tx]; ++kx) {
                T* d = dw + long(ky * 3 + kx) * len + long(ci) * Cout;
                for (int co = 0; co < Cout; ++co) d[co] += g[co];
              }
          }
}

template <class T>
void upsampled_scatter(int N, int h, int w, int C, const T* ys, T* y) {
  const long W2 = 2L * w, Ws = w + 1, Cs = 4L * C;
#pragma omp parallel for collapse(2) schedule(static)
  for (int n = 0; n < N; ++n)
    for (int Y = 0; Y < 2 * h; ++Y) {
      const int i = Y / 2, a = Y % 2;
      T* d = y + (long(n) * 2 * h + Y) * W2 * C;
      for (int X = 0; X < 2 * w; ++X) {
        const int j = X / 2, b = X % 2;
        const T* s = ys + ((long(n) * (h + 1) + i + a) * Ws + j + b) * Cs + (2 * a + b) * C;
        std::memcpy(d + long(X) * C, s, sizeof(T) * size_t(C));
      }
    }
}

template <class T>
void upsampled_gather(int N, int h, int w, int C, const T* dy, T* ys) {
  const long W2 = 2L * w, Ws = w + 1, Cs = 4L * C;
#pragma omp parallel for collapse(2) schedule(static)
  for (int n = 0; n < N; ++n)
    for (int r = 0; r <= h; ++r) {
      T* d = ys + (long(n) * (h + 1) + r) * Ws * Cs;
      for (int q = 0; q <= w; ++q)
        for (int a = 0; a < 2; ++a)
          for (int b = 0; b < 2; ++b) {
            T* dd = d + long(q) * Cs + (2 * a + b) * C;
            const int i = r - a, j = q - b;
            if (i < 0 || i >= h || j < 0 || j >= w)
              std::memset(dd, 0, sizeof(T) * size_t(C));
            else
              std::memcpy(dd, dy + ((long(n) * 2 * h + 2 * i + a) * W2 + 2 * j + b) * C, sizeof(T) * size_t(C));
          }
    }
}

#define MONDI_UPSAMPLED(T)                                                                 \
  template void upsampled_stacked_weights<T>(int, int, const T*, T*);                     \
  template void upsampled_stacked_weights_adjoint<T>(int, int, const T*, T*);             \
  template void upsampled_scatter<T>(int, int, int, int, const T*, T*);                   \
  template void upsampled_gather<T>(int, int, int, int, const T*, T*);
MONDI_UPSAMPLED(float)
MONDI_UPSAMPLED(double)
#undef MONDI_UPSAMPLED

}  // namespace mondi::kernels
