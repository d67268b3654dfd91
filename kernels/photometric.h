#pragma once
// Photometric and depth-regularisation terms of docs/reference-behaviour.md §Photometric on NHWC buffers.
//
// Colour residual (per pixel, summed over channels), a = reconstruction Î, b = target I:
//   c(p) = Σ_ch |a_ch(p) − b_ch(p)|                     a, b: [P][C], c: [P] (P = N·H·W pixels)
//   da += dc·sign(a − b),  db −= dc·sign(a − b),  sign(0) = 0
//
// Edge-aware smoothness of a depth map d [N][H][W] (1 channel) with image I [N][H][W][C] (§Photometric):
//   ∂x f(u) = f(u) − f(u+1),  ∂y f(v) = f(v) − f(v+1)
//   λx = exp(−mean_ch |∂x I|)·w(v,u),  λy = exp(−mean_ch |∂y I|)·w(v,u)    (w = 1 − Q, or 1 if null;
//   sampled at the left / upper pixel of each difference)
//   ℓ_sm = mean_{N·H·(W−1)}(λx|∂x d|) + mean_{N·(H−1)·W}(λy|∂y d|)
//   (a term whose grid is empty, W = 1 or H = 1, contributes 0)
//   dd(u) += g·[kx λx(u) sgn ∂x d(u) − kx λx(u−1) sgn ∂x d(u−1)] + same along v, kx = 1/(N·H·(W−1))
//   No gradient to I or w (both are constants in the reference).
//
// Sparse-depth L1 (§Photometric), d, z, v: [N][HW]:
//   ℓ_sz = (1/N) Σ_n [Σ_p v|d − z| / Σ_p v];  an image with Σ_p v = 0 contributes 0 (still counted in N)
//   dd += g·v·sign(d − z) / (N·Σ_p v)
//   v may be any non-negative weight map, so this is also the normalised-L1 distillation term of §Losses.
//
// Forwards overwrite their output or return the scalar loss; backwards ADD into the gradients (null
// gradient pointers are skipped). Scalar losses are reduced in double in a fixed order (per row or per
// image, then serially), so results are bitwise identical for any OpenMP thread count. The *_ref
// templates are the plain loops (float and double) the fast kernels are tested against.
#include <cstdint>

namespace mondi::kernels {

void color_l1_forward(int64_t P, int C, const float* a, const float* b, float* c);
void color_l1_backward(int64_t P, int C, const float* a, const float* b, const float* dc, float* da, float* db);
template <class T> void color_l1_forward_ref(int64_t P, int C, const T* a, const T* b, T* c);
template <class T>
void color_l1_backward_ref(int64_t P, int C, const T* a, const T* b, const T* dc, T* da, T* db);

double smoothness_forward(int N, int H, int W, int C, const float* d, const float* img, const float* w);
void smoothness_backward(int N, int H, int W, int C, const float* d, const float* img, const float* w, double g,
                         float* dd);
template <class T> T smoothness_forward_ref(int N, int H, int W, int C, const T* d, const T* img, const T* w);
template <class T>
void smoothness_backward_ref(int N, int H, int W, int C, const T* d, const T* img, const T* w, T g, T* dd);

double sparse_l1_forward(int N, int64_t HW, const float* d, const float* z, const float* v);
void sparse_l1_backward(int N, int64_t HW, const float* d, const float* z, const float* v, double g, float* dd);
template <class T> T sparse_l1_forward_ref(int N, int64_t HW, const T* d, const T* z, const T* v);
template <class T> void sparse_l1_backward_ref(int N, int64_t HW, const T* d, const T* z, const T* v, T g, T* dd);

}  // namespace mondi::kernels
