#pragma once
// Per-pixel structural residual between two NHWC images x, y: [N][H][W][C] -> s: [N][H][W][1]
// (docs/reference-behaviour.md §Photometric). Per channel, 3x3 box means over the images reflect-padded by one pixel (mirror without
// repeating the edge, torch ReflectionPad2d(1)), divisor 9:
//   μx, μy, Exx, Eyy, Exy;  σx = Exx − μx², σy = Eyy − μy², σxy = Exy − μx·μy
//   SSIM = (2μxμy + C1)(2σxy + C2) / ((μx² + μy² + C1)(σx + σy + C2)),  C1 = 1e-4, C2 = 9e-4
// and the score
//   ReferenceClampedSum (default, the code):  s = Σ_ch clamp((1 − SSIM)/2, 0, 1)      range [0, C]
//   PaperOneMinusMean   (the paper's 1−SSIM): s = (1/C) Σ_ch (1 − SSIM)                range [0, 2]
//
// Gradient: with A = 2μxμy + C1, B = 2σxy + C2, P = μx² + μy² + C1, D = σx + σy + C2 and g = ∂L/∂SSIM
// (−½·ds inside the clamp range 0 ≤ (1−SSIM)/2 ≤ 1, 0 outside; −ds/C for the paper variant):
//   ∂L/∂μx = g·2/(P·D)·[μy(B − A) − SSIM·μx(D − P)]      ∂L/∂μy = same with x↔y
//   ∂L/∂Exx = ∂L/∂Eyy = −g·SSIM/D                         ∂L/∂Exy = g·2A/(P·D)
//   dx(q) += (1/9) Σ_{p ∋ q} [∂L/∂μx(p) + 2x(q)·∂L/∂Exx(p) + y(q)·∂L/∂Exy(p)]   (dy symmetric)
// where Σ_{p ∋ q} is the transpose of the reflect-padded box filter (a source next to the border is
// counted twice by the mirrored window).
//
// Fast kernels: one streaming pass per (image, band of rows) with three rows of horizontal running
// sums of x, y, x², y², xy (and, for the backward, three rows of per-pixel coefficients that are then
// gathered by the transposed box filter; no scatter). Output values do not depend on the band split,
// so results are bitwise identical for any OpenMP thread count. H, W ≥ 2 (reflection needs it).
// Forward overwrites s; backward ADDS into dx and dy (either may be null).
// The *_ref templates are the plain loops (float and double) the fast kernels are tested against.
namespace mondi::kernels {

enum class SsimScore { ReferenceClampedSum, PaperOneMinusMean };

inline constexpr double kSsimC1 = 1e-4;
inline constexpr double kSsimC2 = 9e-4;

void ssim_residual_forward(int N, int H, int W, int C, const float* x, const float* y, float* s,
                           SsimScore mode = SsimScore::ReferenceClampedSum);
void ssim_residual_backward(int N, int H, int W, int C, const float* x, const float* y, const float* ds,
                            float* dx, float* dy, SsimScore mode = SsimScore::ReferenceClampedSum);

template <class T>
void ssim_residual_forward_ref(int N, int H, int W, int C, const T* x, const T* y, T* s,
                               SsimScore mode = SsimScore::ReferenceClampedSum);
template <class T>
void ssim_residual_backward_ref(int N, int H, int W, int C, const T* x, const T* y, const T* ds, T* dx, T* dy,
                                SsimScore mode = SsimScore::ReferenceClampedSum);

}  // namespace mondi::kernels
