#pragma once
// Depthwise 2-D convolution (groups = Cin = Cout = C) on NHWC activations, weights [KH][KW][C]
// (the HWIO layout of conv_geom.h with Cin/groups = 1):
//   forward:          y[n,oy,ox,c]  = Σ_{ky,kx} x[n, oy·s−p+ky, ox·s−p+kx, c] · w[ky,kx,c]
//   backward_data:    dx[n,iy,ix,c] += Σ_{ky,kx} dy[n, (iy+p−ky)/s, (ix+p−kx)/s, c] · w[ky,kx,c]
//                     (only taps whose quotients are exact and inside the output)
//   backward_weights: dw[ky,kx,c]  += Σ_{n,oy,ox} x[n, oy·s−p+ky, ox·s−p+kx, c] · dy[n,oy,ox,c]
// Zero padding outside the image. The fast kernels vectorise over channels and split work by output
// rows (backward_weights: fixed row chunks whose partial sums are added in chunk order), so results do
// not depend on the thread count. The *_ref templates are the plain loops they are tested against.
#include "kernels/conv_geom.h"

namespace mondi::kernels {

void depthwise_forward(const ConvGeom& g, const float* x, const float* w, float* y);
void depthwise_backward_data(const ConvGeom& g, const float* dy, const float* w, float* dx, bool accumulate = true);
void depthwise_backward_weights(const ConvGeom& g, const float* x, const float* dy, float* dw);

template <class T> void depthwise_forward_ref(const ConvGeom& g, const T* x, const T* w, T* y);
template <class T> void depthwise_backward_data_ref(const ConvGeom& g, const T* dy, const T* w, T* dx);
template <class T> void depthwise_backward_weights_ref(const ConvGeom& g, const T* x, const T* dy, T* dw);

}  // namespace mondi::kernels
