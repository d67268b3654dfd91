// Depthwise convolution, fast (channels in SIMD vectors) and reference; math in depthwise.h.
#include "kernels/depthwise.h"

#include <xsimd/xsimd.hpp>

#include "kernels/simd_fma.h"

#include <algorithm>
#include <stdexcept>
#include <vector>

#include "kernels/scratch.h"

namespace mondi::kernels {

namespace {

using vfloat = xsimd::batch<float>;
constexpr int L = int(vfloat::size);
constexpr int kMaxChunks = 32;  // backward_weights: at most this many fixed row chunks

void check_depthwise(const ConvGeom& g) {
  g.validate();
  if (g.Cin != g.Cout || g.groups != g.Cin)
    throw std::invalid_argument("depthwise conv needs groups == Cin == Cout, got " + g.str());
}

}  // namespace

void depthwise_forward(const ConvGeom& g, const float* x, const float* w, float* y) {
  check_depthwise(g);
  const int Ho = g.Ho(), Wo = g.Wo(), C = g.Cin, s = g.stride, pd = g.pad;
  const int Cv = C / L * L;
#pragma omp parallel for schedule(static) if (g.macs() > 1e5)
  for (int r = 0; r < g.N * Ho; ++r) {
    const int n = r / Ho, oy = r % Ho;
    for (int ox = 0; ox < Wo; ++ox) {
      float* yp = y + (long(r) * Wo + ox) * C;
      for (int c = 0; c < C; c += L) {
        const bool vec = c < Cv;
        vfloat acc(0.f);
        float sacc[L] = {};
        for (int ky = 0; ky < g.KH; ++ky) {
          const int iy = oy * s - pd + ky;
          if (iy < 0 || iy >= g.H) continue;
          for (int kx = 0; kx < g.KW; ++kx) {
            const int ix = ox * s - pd + kx;
            if (ix < 0 || ix >= g.W) continue;
            const float* xp = x + ((long(n) * g.H + iy) * g.W + ix) * C + c;
            const float* wp = w + long(ky * g.KW + kx) * C + c;
            if (vec)
              acc = fmadd(vfloat::load_unaligned(xp), vfloat::load_unaligned(wp), acc);
            else
              for (int j = 0; j < C - c; ++j) sacc[j] += xp[j] * wp[j];
          }
        }
        if (vec)
          acc.store_unaligned(yp + c);
        else
          for (int j = 0; j < C - c; ++j) yp[c + j] = sacc[j];
      }
    }
  }
}

void depthwise_backward_data(const ConvGeom& g, const float* dy, const float* w, float* dx, bool accumulate) {
  check_depthwise(g);
  const int Ho = g.Ho(), Wo = g.Wo(), C = g.Cin, s = g.stride, pd = g.pad;
  const int Cv = C / L * L;
#pragma omp parallel for schedule(static) if (g.macs() > 1e5)
  for (int r = 0; r < g.N * g.H; ++r) {
    const int n = r / g.H, iy = r % g.H;
    for (int ix = 0; ix < g.W; ++ix) {
      float* xp = dx + (long(r) * g.W + ix) * C;
      for (int c = 0; c < C; c += L) {
        const bool vec = c < Cv;
        vfloat acc(0.f);
        float sacc[L] = {};
        for (int ky = 0; ky < g.KH; ++ky) {
          const int ny = iy + pd - ky;
          if (ny < 0 || ny % s || ny / s >= Ho) continue;
          for (int kx = 0; kx < g.KW; ++kx) {
            const int nx = ix + pd - kx;
            if (nx < 0 || nx % s || nx / s >= Wo) continue;
            const float* dp = dy + ((long(n) * Ho + ny / s) * Wo + nx / s) * C + c;
            const float* wp = w + long(ky * g.KW + kx) * C + c;
            if (vec)
              acc = fmadd(vfloat::load_unaligned(dp), vfloat::load_unaligned(wp), acc);
            else
              for (int j = 0; j < C - c; ++j) sacc[j] += dp[j] * wp[j];
          }
        }
        if (vec)
          (accumulate ? vfloat::load_unaligned(xp + c) + acc : acc).store_unaligned(xp + c);
        else
          for (int j = 0; j < C - c; ++j) xp[c + j] = accumulate ? xp[c + j] + sacc[j] : sacc[j];
      }
    }
  }
}

void depthwise_backward_weights(const ConvGeom& g, const float* x, const float* dy, float* dw) {
  check_depthwise(g);
  const int Ho = g.Ho(), Wo = g.Wo(), C = g.Cin, s = g.stride, pd = g.pad;
  const int T = g.KH * g.KW, R = g.N * Ho;
  const int rpc = (R + kMaxChunks - 1) / kMaxChunks;  // output rows per chunk
  const int nc = (R + rpc - 1) / rpc;
  const long wsz = long(T) * C;
  float* part = thread_scratch(ScratchSlot::DepthwiseWgradPartials).get(size_t(nc * wsz));
  const int ncb = (C + L - 1) / L;
#pragma omp parallel for schedule(dynamic, 1) if (g.macs() > 1e5)
  for (int it = 0; it < nc * ncb; ++it) {
    const int ch = it / ncb, c = it % ncb * L;
    const int cw = std::min(L, C - c);
    std::vector<vfloat> acc(T, vfloat(0.f));
    std::vector<float> sacc(size_t(T) * L, 0.f);
    for (int r = ch * rpc; r < std::min(R, (ch + 1) * rpc); ++r) {
      const int n = r / Ho, oy = r % Ho;
      for (int ox = 0; ox < Wo; ++ox) {
        const float* dp = dy + (long(r) * Wo + ox) * C + c;
        const vfloat d = cw == L ? vfloat::load_unaligned(dp) : vfloat(0.f);
        for (int ky = 0; ky < g.KH; ++ky) {
          const int iy = oy * s - pd + ky;
          if (iy < 0 || iy >= g.H) continue;
          for (int kx = 0; kx < g.KW; ++kx) {
            const int ix = ox * s - pd + kx;
            if (ix < 0 || ix >= g.W) continue;
            const float* xp = x + ((long(n) * g.H + iy) * g.W + ix) * C + c;
            const int t = ky * g.KW + kx;
            if (cw == L)
              acc[t] = fmadd(vfloat::load_unaligned(xp), d, acc[t]);
            else
              for (int j = 0; j < cw; ++j) sacc[t * L + j] += xp[j] * dp[j];
          }
        }
      }
    }
    for (int t = 0; t < T; ++t) {
      float* pp = part + ch * wsz + long(t) * C + c;
      if (cw == L)
        acc[t].store_unaligned(pp);
      else
        for (int j = 0; j < cw; ++j) pp[j] = sacc[t * L + j];
    }
  }
#pragma omp parallel for schedule(static) if (g.macs() > 1e5)
  for (long i = 0; i < wsz; ++i) {
    float t = part[i];
    for (int ch = 1; ch < nc; ++ch) t += part[ch * wsz + i];
    dw[i] += t;
  }
}

template <class T>
void depthwise_forward_ref(const ConvGeom& g, const T* x, const T* w, T* y) {
  check_depthwise(g);
  const int Ho = g.Ho(), Wo = g.Wo(), C = g.Cin;
  for (int n = 0; n < g.N; ++n)
    for (int oy = 0; oy < Ho; ++oy)
      for (int ox = 0; ox < Wo; ++ox)
        for (int c = 0; c < C; ++c) {
          T s = 0;
          for (int ky = 0; ky < g.KH; ++ky)
            for (int kx = 0; kx < g.KW; ++kx) {
              const int iy = oy * g.stride - g.pad + ky, ix = ox * g.stride - g.pad + kx;
              if (iy < 0 || iy >= g.H || ix < 0 || ix >= g.W) continue;
              s += x[((long(n) * g.H + iy) * g.W + ix) * C + c] * w[long(ky * g.KW + kx) * C + c];
            }
          y[((long(n) * Ho + oy) * Wo + ox) * C + c] = s;
        }
}

template <class T>
void depthwise_backward_data_ref(const ConvGeom& g, const T* dy, const T* w, T* dx) {
  check_depthwise(g);
  const int Ho = g.Ho(), Wo = g.Wo(), C = g.Cin;
  for (int n = 0; n < g.N; ++n)
    for (int oy = 0; oy < Ho; ++oy)
      for (int ox = 0; ox < Wo; ++ox)
        for (int ky = 0; ky < g.KH; ++ky)
          for (int kx = 0; kx < g.KW; ++kx) {
            const int iy = oy * g.stride - g.pad + ky, ix = ox * g.stride - g.pad + kx;
            if (iy < 0 || iy >= g.H || ix < 0 || ix >= g.W) continue;
            for (int c = 0; c < C; ++c)
              dx[((long(n) * g.H + iy) * g.W + ix) * C + c] +=
                  dy[((long(n) * Ho + oy) * Wo + ox) * C + c] * w[long(ky * g.KW + kx) * C + c];
          }
}

template <class T>
void depthwise_backward_weights_ref(const ConvGeom& g, const T* x, const T* dy, T* dw) {
  check_depthwise(g);
  const int Ho = g.Ho(), Wo = g.Wo(), C = g.Cin;
  for (int ky = 0; ky < g.KH; ++ky)
    for (int kx = 0; kx < g.KW; ++kx)
      for (int c = 0; c < C; ++c) {
        T s = 0;
        for (int n = 0; n < g.N; ++n)
          for (int oy = 0; oy < Ho; ++oy)
            for (int ox = 0; ox < Wo; ++ox) {
              const int iy = oy * g.stride - g.pad + ky, ix = ox * g.stride - g.pad + kx;
              if (iy < 0 || iy >= g.H || ix < 0 || ix >= g.W) continue;
              s += x[((long(n) * g.H + iy) * g.W + ix) * C + c] * dy[((long(n) * Ho + oy) * Wo + ox) * C + c];
            }
        dw[long(ky * g.KW + kx) * C + c] += s;
      }
}

#define MONDI_DW_REF(T)                                                                           \
  template void depthwise_forward_ref<T>(const ConvGeom&, const T*, const T*, T*);               \
  template void depthwise_backward_data_ref<T>(const ConvGeom&, const T*, const T*, T*);         \
  template void depthwise_backward_weights_ref<T>(const ConvGeom&, const T*, const T*, T*);
MONDI_DW_REF(float)
MONDI_DW_REF(double)
#undef MONDI_DW_REF

}  // namespace mondi::kernels
