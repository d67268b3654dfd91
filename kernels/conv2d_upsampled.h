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
// 4 phases × 4 taps are 16 multiply-adds per 4 outputs and input channel, against 36 for the upsampled
// map. The gradients follow from the same decomposition:
//   dx = Σ_ab  dy_ab ⋆ᵀ w_ab,     dw[ky][kx] = Σ_{ab, ty ∋ ky, tx ∋ kx}  dw_ab[ty][tx],  dw_ab = xᵀ ⋆ dy_ab,
// with dy_ab the phase's outputs of dy laid out as the 2×2 convolution's (h+1)×(w+1) output (zero on the
// row and column no output of the phase maps to).
#include <cstdint>

namespace mondi::kernels {

// wp [4][2][2][Cin][Cout] (phase p = 2a + b) from w [3][3][Cin][Cout].
template <class T> void upsampled_phase_weights(int Cin, int Cout, const T* w, T* wp);
// dw [3][3][Cin][Cout] += the adjoint of upsampled_phase_weights applied to dwp [4][2][2][Cin][Cout].
template <class T> void upsampled_phase_weights_adjoint(int Cin, int Cout, const T* dwp, T* dw);
// y[n, 2i + a, 2j + b, :] = yp[n, i + a, j + b, :] for the phase's outputs; yp is [N][h+1][w+1][C].
template <class T> void upsampled_phase_scatter(int N, int h, int w, int C, int a, int b, const T* yp, T* y);
// dyp[n, i + a, j + b, :] = dy[n, 2i + a, 2j + b, :], and zero on the phase's unused row and column.
template <class T> void upsampled_phase_gather(int N, int h, int w, int C, int a, int b, const T* dy, T* dyp);

}  // namespace mondi::kernels
