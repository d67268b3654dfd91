#pragma once
// Single-precision GEMM on row-major buffers:  C[M][N] (+)= A[M][K] · B[K][N]
// with leading dimensions lda, ldb, ldc (elements). `accumulate` false overwrites C.
// The fast path packs panels of A and B and runs a register-tiled xsimd micro-kernel; the
// reduction over K always runs in one fixed order, so the result does not depend on the number
// of threads. sgemm_ref is the plain triple loop it is tested against.
#include <cstdint>

#include "kernels/epilogue.h"

namespace mondi::kernels {

// `ep` is applied to every element of C as its tile is stored: C = φ((accumulate ? C : 0) + A·B).
void sgemm(int M, int N, int K, const float* A, int lda, const float* B, int ldb, float* C, int ldc,
           bool accumulate, const Epilogue& ep = {});

// C (+)= Aᵀ·B with A stored [K][M] (lda ≥ M): the weight-gradient shape.
void sgemm_tn(int M, int N, int K, const float* A, int lda, const float* B, int ldb, float* C, int ldc,
              bool accumulate);

// C (+)= A·Bᵀ with B stored [N][K] (ldb ≥ K): the backward-data shape.
void sgemm_nt(int M, int N, int K, const float* A, int lda, const float* B, int ldb, float* C, int ldc,
              bool accumulate);

template <class T>
void gemm_ref(int M, int N, int K, const T* A, int lda, bool transA, const T* B, int ldb, bool transB, T* C,
              int ldc, bool accumulate);

}  // namespace mondi::kernels
