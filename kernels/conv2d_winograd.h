#pragma once
// Stride-1 convolutions by Winograd's minimal filtering (Lavin & Gray 2016): F(2×2, 3×3) for 3×3 kernels and
// F(2×2, 2×2) for 2×2 kernels (the output phases of conv2d_upsampled).
//
// Each 2×2 block of outputs (a tile) is computed from the α×α input patch d around it (α = 2 + R − 1):
//   Y = Aᵀ [ (G g Gᵀ) ⊙ (Bᵀ d B) ] A,        per input channel i and output channel c,
// and the sum over i is, for each of the α² positions ξ of the transform, one GEMM
//   M_ξ[tile][c] = Σ_i V_ξ[tile][i] · U_ξ[i][c],   V = Bᵀ d B,  U = G g Gᵀ,
// run on the register-tiled micro-kernel. The transforms cost O(channels) per tile, not O(i·c).
//
//   F(2×2, 3×3), α = 4:  Bᵀ = [1 0 −1 0; 0 1 1 0; 0 −1 1 0; 0 1 0 −1],  G = [1 0 0; ½ ½ ½; ½ −½ ½; 0 0 1],
//                        Aᵀ = [1 1 1 0; 0 1 −1 −1]:  16 multiplies per tile and channel pair against 36.
//   F(2×2, 2×2), α = 3:  Bᵀ = [1 −1 0; 0 1 0; 0 −1 1],  G = [1 0; 1 1; 0 1],  Aᵀ = [1 1 0; 0 1 1]:
//                        9 multiplies against 16 (1.78× fewer).
// Rounding differs from the direct sum (the transforms add, subtract and halve), by a few ulps of the largest
// terms; on small integers the result is exact (U holds quarters, every sum stays far below 2^24).
//
// Forward:        in = x,  g[u][t] = w[u][t][i][c],               pad p,         out = y (overwritten, epilogue φ).
// Backward data:  in = dy, g[u][t] = w[R−1−u][R−1−t][c][i],       pad R − 1 − p, out = dx (accumulated, or overwritten).
// Backward weights, the adjoint:  dw[u][t][i][c] += Σ_tiles (Gᵀ [ (A dY Aᵀ) ⊙ (Bᵀ d B) ] G)[u][t].
// A work item is a run of consecutive tiles (row by row, image by image), computed by one thread in a fixed
// order, so results do not depend on the thread count.
#include "kernels/conv_geom.h"
#include "kernels/epilogue.h"

namespace mondi::kernels::detail {

// The shapes the three passes below compute: stride 1, one group, a square 3×3 or 2×2 kernel, any padding.
bool winograd_accepts(const ConvGeom& g);

// Whether a pass of a convolution takes this path: a shape it accepts, at least 32 input and output channels
// and enough output tiles (below that the transforms outweigh the saved multiplies).
enum class Pass { Forward, Data, Weights };
bool use_winograd(const ConvGeom& g, Pass pass);

void conv2d_forward_winograd(const ConvGeom& g, const float* x, const float* w, float* y, const Epilogue& ep);
void conv2d_backward_data_winograd(const ConvGeom& g, const float* dy, const float* w, float* dx,
                                   bool accumulate = true);
void conv2d_backward_weights_winograd(const ConvGeom& g, const float* x, const float* dy, float* dw);

}  // namespace mondi::kernels::detail
