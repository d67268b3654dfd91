#pragma once
// Stride-1 convolutions with few output channels, with the taps of a kernel row moved into the GEMM columns.
//
// The implicit GEMM of conv2d.cpp puts the output channels C in the vector lanes. With C ≤ L (L = 16
// lanes; C = 1, 8, 12 and 16 in the student's full-resolution layers) lanes are idle, and every broadcast
// of an input value feeds a single FMA. Here one GEMM per output row r computes, for every input column j,
//
//   U[j][t][c] = Σ_u Σ_i in[n, r − pu + u, j, i] · B[u][t][i][c]        (k = (u, i), columns = (t, c))
//
// and the row is then the sum of KW shifted slices of U, t ascending:
//
//   out[n, r, q, c] (+)= φ(Σ_t U[q − pt + t][t][c])                      (U = 0 for j outside [0, Win))
//
// which multiplies exactly the terms of the convolution: no zero padding in B, KW·C lanes per broadcast.
// Forward:        in = x, B[u][t][i][c] = w[u][t][i][c],               pu = pt = p, out = y (overwritten).
// Backward data:  in = dy, B[u][t][co][ci] = w[KH−1−u][KW−1−t][ci][co], pu = KH−1−p, pt = KW−1−p,
//                 out = dx (accumulated, or overwritten) — a stride-1 backward pass is the forward pass of the flipped,
//                 transposed kernel.
// Each output row is computed by one thread in a fixed order, so results do not depend on the thread count.
#include "kernels/conv_geom.h"
#include "kernels/epilogue.h"

namespace mondi::kernels::detail {

// Whether a stride-1, one-group convolution producing C channels per pixel takes this path.
bool use_tap_columns(const ConvGeom& g, int C);

void conv2d_forward_tap_columns(const ConvGeom& g, const float* x, const float* w, float* y, const Epilogue& ep);
void conv2d_backward_data_tap_columns(const ConvGeom& g, const float* dy, const float* w, float* dx,
                                      bool accumulate = true);

}  // namespace mondi::kernels::detail
