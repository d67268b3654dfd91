#pragma once
// 2-D convolution kernels on NHWC activations and HWIO weights (layout in conv_geom.h).
//
//   forward:          y = x ⋆ w
//   backward_data:    dx += Σ_{co,ky,kx} dy[n, (iy+p-ky)/s, (ix+p-kx)/s, co] · w[ky,kx,ci,co]
//   backward_weights: dw += Σ_{n,oy,ox}  x[n, oy*s-p+ky, ox*s-p+kx, ci] · dy[n,oy,ox,co]
//
// Forward overwrites y; both backward kernels ADD into their outputs (autograd accumulation), except that
// conv2d_backward_data with accumulate = false overwrites dx (a gradient buffer not written before).
// Fast kernels (float) are implicit GEMMs on the packed micro-kernel of gemm.h (no full-image im2col);
// depthwise convs (g.depthwise()) go to the channels-vectorised kernel of depthwise.h. Results are
// bitwise independent of the OpenMP thread count. The *_ref templates (float and double) are the plain
// loops the fast kernels are tested against, and what float64 tensors run on for gradient checks.
#include "kernels/conv_geom.h"
#include "kernels/epilogue.h"

namespace mondi::kernels {

// y = φ(x ⋆ w), φ applied as each output tile is stored (epilogue.h); the reference of the fused
// form is conv2d_forward_ref followed by apply_epilogue_ref.
void conv2d_forward(const ConvGeom& g, const float* x, const float* w, float* y, const Epilogue& ep = {});
void conv2d_backward_data(const ConvGeom& g, const float* dy, const float* w, float* dx, bool accumulate = true);
void conv2d_backward_weights(const ConvGeom& g, const float* x, const float* dy, float* dw);

template <class T> void conv2d_forward_ref(const ConvGeom& g, const T* x, const T* w, T* y);
template <class T> void conv2d_backward_data_ref(const ConvGeom& g, const T* dy, const T* w, T* dx);
template <class T> void conv2d_backward_weights_ref(const ConvGeom& g, const T* x, const T* dy, T* dw);

}  // namespace mondi::kernels
