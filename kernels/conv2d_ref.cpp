// Plain-loop reference convolutions (see conv2d.h for the math); float and double.
#include "kernels/conv2d.h"

namespace mondi::kernels {

template <class T>
void conv2d_forward_ref(const ConvGeom& g, const T* x, const T* w, T* y) {
  g.validate();
  const int Ho = g.Ho(), Wo = g.Wo(), cig = g.cin_g(), cog = g.cout_g();
  for (int n = 0; n < g.N; ++n)
    for (int oy = 0; oy < Ho; ++oy)
      for (int ox = 0; ox < Wo; ++ox)
        for (int co = 0; co < g.Cout; ++co) {
          const int c0 = co / cog * cig;
          T s = 0;
          for (int ky = 0; ky < g.KH; ++ky)
            for (int kx = 0; kx < g.KW; ++kx) {
              const int iy = oy * g.stride - g.pad + ky, ix = ox * g.stride - g.pad + kx;
              if (iy < 0 || iy >= g.H || ix < 0 || ix >= g.W) continue;
              const T* xp = x + ((long(n) * g.H + iy) * g.W + ix) * g.Cin + c0;
              const T* wp = w + long(ky * g.KW + kx) * cig * g.Cout + co;
              for (int ci = 0; ci < cig; ++ci) s += xp[ci] * wp[long(ci) * g.Cout];
            }
          y[((long(n) * Ho + oy) * Wo + ox) * g.Cout + co] = s;
        }
}

template <class T>
void conv2d_backward_data_ref(const ConvGeom& g, const T* dy, const T* w, T* dx) {
  g.validate();
  const int Ho = g.Ho(), Wo = g.Wo(), cig = g.cin_g(), cog = g.cout_g();
  for (int n = 0; n < g.N; ++n)
    for (int oy = 0; oy < Ho; ++oy)
      for (int ox = 0; ox < Wo; ++ox)
        for (int co = 0; co < g.Cout; ++co) {
          const int c0 = co / cog * cig;
          const T d = dy[((long(n) * Ho + oy) * Wo + ox) * g.Cout + co];
          for (int ky = 0; ky < g.KH; ++ky)
            for (int kx = 0; kx < g.KW; ++kx) {
              const int iy = oy * g.stride - g.pad + ky, ix = ox * g.stride - g.pad + kx;
              if (iy < 0 || iy >= g.H || ix < 0 || ix >= g.W) continue;
              T* xp = dx + ((long(n) * g.H + iy) * g.W + ix) * g.Cin + c0;
              const T* wp = w + long(ky * g.KW + kx) * cig * g.Cout + co;
              for (int ci = 0; ci < cig; ++ci) xp[ci] += d * wp[long(ci) * g.Cout];
            }
        }
}

template <class T>
void conv2d_backward_weights_ref(const ConvGeom& g, const T* x, const T* dy, T* dw) {
  g.validate();
  const int Ho = g.Ho(), Wo = g.Wo(), cig = g.cin_g(), cog = g.cout_g();
  for (int ky = 0; ky < g.KH; ++ky)
    for (int kx = 0; kx < g.KW; ++kx)
      for (int ci = 0; ci < cig; ++ci)
        for (int co = 0; co < g.Cout; ++co) {
          const int c = co / cog * cig + ci;
          T s = 0;
          for (int n = 0; n < g.N; ++n)
            for (int oy = 0; oy < Ho; ++oy)
              for (int ox = 0; ox < Wo; ++ox) {
                const int iy = oy * g.stride - g.pad + ky, ix = ox * g.stride - g.pad + kx;
                if (iy < 0 || iy >= g.H || ix < 0 || ix >= g.W) continue;
                s += x[((long(n) * g.H + iy) * g.W + ix) * g.Cin + c] *
                     dy[((long(n) * Ho + oy) * Wo + ox) * g.Cout + co];
              }
          dw[(long(ky * g.KW + kx) * cig + ci) * g.Cout + co] += s;
        }
}

#define MONDI_CONV_REF(T)                                                                        \
  template void conv2d_forward_ref<T>(const ConvGeom&, const T*, const T*, T*);                  \
  template void conv2d_backward_data_ref<T>(const ConvGeom&, const T*, const T*, T*);            \
  template void conv2d_backward_weights_ref<T>(const ConvGeom&, const T*, const T*, T*);
MONDI_CONV_REF(float)
MONDI_CONV_REF(double)
#undef MONDI_CONV_REF

}  // namespace mondi::kernels
