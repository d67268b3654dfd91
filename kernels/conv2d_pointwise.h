#pragma once
// Pointwise (1×1, stride 1, one group) products with few output channels, the pixels packed into the
// SIMD lanes:
//   C[m][n] = φ((accumulate ? C[m][n] : 0) + Σ_k A[m][k]·B[k][n]),   m < M, n < N,
// where N divides the SIMD width L and G = L/N is 2 or 4, so G consecutive rows of C fill one vector
// and every store is a whole vector. The register-tiled micro-kernel (gemm_microkernel.h) holds one row
// per vector instead: it uses N of its L lanes and stores each row lane by lane.
// Each lane sums k in ascending order, from 0, with one FMA per term, then adds C and applies φ, as the
// micro-kernel does, so the two paths give the same bits.
//   conv forward:        A = x [pixels][Cin],   B = w [Cin][Cout],   N = Cout
//   conv backward-data:  A = dy [pixels][Cout], B(k, n) = w[n][k],  N = Cin
// and the weight gradient over one block of pixels (conv backward-weights, N = Cout), lane j of vector v
// holding input channel ci = v·G + j / N and output channel co = j mod N:
//   part[ci][co] = (accumulate ? part[ci][co] : 0) + Σ_m x[m][ci]·dy[m][co],   m ascending, from 0,
// the sum the micro-kernel forms for one pixel block, so that too has the same bits.
#include "kernels/epilogue.h"

namespace mondi::kernels {

// True when a product with N output columns takes the lane-packed path on this build's SIMD width.
bool pointwise_narrow_fits(int N);

// C[m·N + n] as above, with A(m, k) = A[m·lda + k] and B(k, n) = B[k·brs + n·bcs]; C is dense (row
// stride N). Throws std::invalid_argument unless pointwise_narrow_fits(N).
void pointwise_narrow(int M, int N, int K, const float* A, int lda, const float* B, long brs, long bcs, float* C,
                      bool accumulate, const Epilogue& ep = {});

// part[ci·N + co] as above for ci < Cin, co < N, over M rows of x (x(m, ci) = x[m·ldx + ci]) and of a
// dense dy [M][N]. Throws std::invalid_argument unless pointwise_narrow_fits(N).
void pointwise_narrow_wgrad(int M, int Cin, int N, const float* x, int ldx, const float* dy, float* part,
                            bool accumulate);

}  // namespace mondi::kernels
