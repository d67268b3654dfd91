#pragma once
// Stride-1 3×3 convolutions by Winograd's minimal filtering F(2×2, 3×3) (Lavin & Gray 2016).
//
// Each 2×2 block of outputs (a tile) is computed from the 4×4 input patch d around it:
//   Y = Aᵀ [ (G g Gᵀ) ⊙ (Bᵀ d B) ] A,        per input channel i and output channel c,
//   Bᵀ = [1 0 −1 0; 0 1 1 0; 0 −1 1 0; 0 1 0 −1],  G = [1 0 0; ½ ½ ½; ½ −½ ½; 0 0 1],  Aᵀ = [1 1 1 0; 0 1 −1 −1],
// and the sum over i is, for each of the 16 positions ξ of the 4×4 transform, one GEMM
//   M_ξ[tile][c] = Σ_i V_ξ[tile][i] · U_ξ[i][c],   V = Bᵀ d B,  U = G g Gᵀ,
// run on the register-tiled micro-kernel. That is 16 multiplies per tile and channel pair where the direct
// convolution needs 36 (2.25× fewer), plus the transforms, which cost O(channels) per tile, not O(i·c).
// Rounding differs from the direct sum (the transforms add and halve), by a few ulps of the largest terms;
// on small integers the result is exact (U holds quarters, every sum stays far below 2^24).
//
// Forward:        in = x,  g[u][t] = w[u][t][i][c],       pad p,     out = y (overwritten, epilogue φ).
// Backward data:  in = dy, g[u][t] = w[2−u][2−t][c][i],   pad 2 − p, out = dx (accumulated, or overwritten).
// Backward weights, the adjoint:  dw[u][t][i][c] += Σ_tiles (Gᵀ [ (A dY Aᵀ) ⊙ (Bᵀ d B) ] G)[u][t].
// A work item is a run of consecutive tiles (row by row, image by image), computed by one thread in a fixed
// order, so results do not depend on the thread count.
#include "kernels/conv_geom.h"
#include "kernels/epilogue.h"

namespace mondi::kernels::detail {

// Whether a pass of a convolution takes this path: stride 1, 3×3, one group, at least 32 input and output
// channels and enough output tiles (below that the transforms outweigh the saved multiplies).
enum class Pass { Forward, Data, Weights };
bool use_winograd(const ConvGeom& g, Pass pass);

void conv2d_forward_winograd(const ConvGeom& g, const float* x, const float* w, float* y, const Epilogue& ep);
void conv2d_backward_data_winograd(const ConvGeom& g, const float* dy, const float* w, float* dx,
                                   bool accumulate = true);
void conv2d_backward_weights_winograd(const ConvGeom& g, const float* x, const float* dy, float* dw);

}  // namespace mondi::kernels::detail
