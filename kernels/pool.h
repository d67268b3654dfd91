#pragma once
// Stride-1 s×s pooling with padding ⌊s/2⌋ on NHWC buffers x, y: [N][H][W][C], odd s ≥ 1 (any size,
// also larger than the image); out-of-image samples are ignored (docs/reference-behaviour.md §S2D):
//   Max:         y(p) = max_{q ∈ win(p)} x(q)                      (zeros participate)
//   MinNonZero:  y(p) = min_{q ∈ win(p), x(q) ≠ 0} x(q), 0 if the window holds no non-zero value
//                (the S2D min pool: −max_pool(where(z = 0, −999, −z)) with 999 → 0, for depths < 999)
// arg(p) = the source pixel v·W + u (within image n, same channel) the output was taken from, −1 when
// MinNonZero found no non-zero value. Ties: the FIRST candidate in row-major order within the window
// (smallest row, then smallest column), the rule of PyTorch's CPU max_pool2d. Inputs must be finite.
//   backward: dx(arg(p)) += dy(p)   (nothing for arg = −1)
//
// Fast forward: van Herk/Gil-Werman separable passes (columns vectorised over W·C, then rows), about
// three comparisons per element and pass whatever s is. Both passes compare (value, source index)
// lexicographically, so the separable result is exactly the row-major-first winner of the 2-D window.
// Fast backward: scatter per (image, band of ≥ 2⌊s/2⌋ rows) in two phases (even bands, then odd bands),
// so concurrently processed bands never write the same source element and the order of additions is
// fixed by the shape (for C = 1, runs of consecutive outputs with the same source are summed first). Forward overwrites y and arg (arg may be null); backward ADDS into dx.
// Results are bitwise identical for any OpenMP thread count. H·W must be < 2^24.
#include <cstdint>

namespace mondi::kernels {

enum class PoolKind { Max, MinNonZero };

void pool2d_forward(PoolKind kind, int N, int H, int W, int C, int s, const float* x, float* y, int32_t* arg);
void pool2d_backward(int N, int H, int W, int C, int s, const int32_t* arg, const float* dy, float* dx);

template <class T>
void pool2d_forward_ref(PoolKind kind, int N, int H, int W, int C, int s, const T* x, T* y, int32_t* arg);
template <class T>
void pool2d_backward_ref(int N, int H, int W, int C, const int32_t* arg, const T* dy, T* dx);

// docs/reference-behaviour.md §Ensemble step 3: z̃(p) = smallest non-zero value of z [N][H][W] in the 3×3 window around p, 0 if none.
inline void sparse_min_dilate3(int N, int H, int W, const float* z, float* out, int32_t* arg = nullptr) {
  pool2d_forward(PoolKind::MinNonZero, N, H, W, 1, 3, z, out, arg);
}

}  // namespace mondi::kernels
