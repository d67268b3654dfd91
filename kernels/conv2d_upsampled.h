#pragma once
// A 3×3, stride-1, pad-1 convolution of a 2× nearest-upsampled map, without forming the upsampled map:
//
//   y = up₂(x) ⋆ w,   up₂(x)[n, Y, X, c] = x[n, ⌊Y/2⌋, ⌊X/2⌋, c],   x [N][h][w][Cin] → y [N][2h][2w][Cout].
//
// Output phase (a, b) ∈ {0,1}² (the outputs Y = 2i + a, X = 2j + b) reads the rows ⌊(2i + a + ky − 1)/2⌋ of
// x, which are i − 1 + a + ty for the two taps ty ∈ {0, 1}. So each phase is a 2×2 convolution of x with
// zero padding 1, whose output (i + a, j + b) is y[2i + a, 2j + b], and whose kernel sums the 3×3 taps that
// land on the same pixel of x:
//
//   w_ab[ty][tx] = Σ_{ky ∈ R(a, ty)} Σ_{kx ∈ R(b, tx)} w[ky][kx],
//   R(0, 0) = {0},  R(0, 1) = {1, 2},  R(1, 0) = {0, 1},  R(1, 1) = {2}.
//
// All four phases read the same 2×2 windows of x, so they run as one 2×2 convolution with the phases stacked
// along its output channels, ws[ty][tx][ci][p·Cout + co] = w_p[ty][tx][ci][co] (p = 2a + b): one pass over x,
// and a GEMM 4·Cout wide. Its (h+1)×(w+1) output holds phase p's outputs in channels [p·Cout, (p+1)·Cout),
// at (i + a, j + b). 4 phases × 4 taps are 16 multiply-adds per 4 outputs and input channel, against 36 for
// the upsampled map. The gradients follow from the same decomposition:
//   dx = dys ⋆ᵀ ws,   dw[ky][kx] = Σ_{p, ty ∋ ky, tx ∋ kx} dws[ty][tx][·][p·Cout + ·],   dws = xᵀ ⋆ dys,
// with dys the stacked layout of dy (zero on the row and column to which no output of a phase maps).
#include <cstdint>

namespace mondi::kernels {

// ws [2][2][Cin][4·Cout] from w [3][3][Cin][Cout].
template <class T> void upsampled_stacked_weights(int Cin, int Cout, const T* w, T* ws);
// dw [3][3][Cin][Cout] += the adjoint of upsampled_stacked_weights applied to dws [2][2][Cin][4·Cout].
template <class T> void upsampled_stacked_weights_adjoint(int Cin, int Cout, const T* dws, T* dw);
// y[n, 2i + a, 2j + b, c] = ys[n, i + a, j + b, (2a + b)·C + c]; ys is [N][h+1][w+1][4·C].
template <class T> void upsampled_scatter(int N, int h, int w, int C, const T* ys, T* y);
// ys[n, i + a, j + b, (2a + b)·C + c] = dy[n, 2i + a, 2j + b, c], and zero where i or j leaves [0, h) × [0, w).
template <class T> void upsampled_gather(int N, int h, int w, int C, const T* dy, T* ys);

}  // namespace mondi::kernels
