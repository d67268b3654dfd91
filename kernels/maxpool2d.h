#pragma once
// k×k max pooling with stride s and padding p on NHWC buffers (padding never wins):
//   y[n,oy,ox,c] = max_{ky,kx} x[n, oy·s−p+ky, ox·s−p+kx, c],  argmax = first in row-major order.
// Backward: dx[argmax] += dy. The arg-max index (flat input pixel) of every output is recorded by the
// forward pass; the backward walks outputs image by image, so images split over threads never share
// a destination.
#include <cstdint>
#include <limits>

namespace mondi::kernels {

struct PoolGeom {
  int N, H, W, C, k, stride, pad;
  int Ho() const { return (H + 2 * pad - k) / stride + 1; }
  int Wo() const { return (W + 2 * pad - k) / stride + 1; }
};

template <class T> void maxpool2d_forward(const PoolGeom& g, const T* x, T* y, int32_t* argmax) {
  const int Ho = g.Ho(), Wo = g.Wo();
#pragma omp parallel for collapse(2) schedule(static)
  for (int n = 0; n < g.N; ++n)
    for (int oy = 0; oy < Ho; ++oy)
      for (int ox = 0; ox < Wo; ++ox)
        for (int c = 0; c < g.C; ++c) {
          T best = -std::numeric_limits<T>::infinity();
          int32_t arg = -1;
          for (int ky = 0; ky < g.k; ++ky) {
            const int iy = oy * g.stride - g.pad + ky;
            if (iy < 0 || iy >= g.H) continue;
            for (int kx = 0; kx < g.k; ++kx) {
              const int ix = ox * g.stride - g.pad + kx;
              if (ix < 0 || ix >= g.W) continue;
              const T v = x[((int64_t(n) * g.H + iy) * g.W + ix) * g.C + c];
              if (v > best || arg < 0) {
                best = v;
                arg = iy * g.W + ix;
              }
            }
          }
          const int64_t o = ((int64_t(n) * Ho + oy) * Wo + ox) * g.C + c;
          y[o] = best;
          argmax[o] = arg;
        }
}

template <class T> void maxpool2d_backward(const PoolGeom& g, const T* dy, const int32_t* argmax, T* dx) {
  const int64_t per_image = int64_t(g.Ho()) * g.Wo() * g.C;
#pragma omp parallel for schedule(static)
  for (int n = 0; n < g.N; ++n) {
    T* d = dx + int64_t(n) * g.H * g.W * g.C;
    for (int64_t o = 0; o < per_image; ++o) {
      const int c = int(o % g.C);
      d[int64_t(argmax[n * per_image + o]) * g.C + c] += dy[n * per_image + o];
    }
  }
}

}  // namespace mondi::kernels
