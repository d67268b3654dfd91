#pragma once
// Bilinear warping ("grid sample") of an NHWC image at per-pixel coordinates in PIXEL units
// (x = column, y = row). The reference's align_corners=True normalisation maps a grid value g to the
// pixel g' = (g + 1)/2 · (size − 1), so pixel coordinates are exactly equivalent (docs/reference-behaviour.md §Reconstruction).
//
//   padding Border: x ← clamp(x, 0, W−1), y ← clamp(y, 0, H−1); dx/dx_raw = 1 strictly inside
//                   (0, W−1), 0 at or beyond the boundary (PyTorch treats the border as clamped).
//   padding Zeros:  corners outside the image read 0.
//   x₀ = ⌊x⌋, y₀ = ⌊y⌋, w = x − x₀, e = 1 − w, n = y − y₀, s = 1 − n
//   out[c] = I(x₀,y₀)[c]·s·e + I(x₀+1,y₀)[c]·s·w + I(x₀,y₀+1)[c]·n·e + I(x₀+1,y₀+1)[c]·n·w
//   dI(corner)[c] += weight(corner) · dout[c]
//   dx += mult_x · Σ_c dout[c]·((I_ne − I_nw)·s + (I_se − I_sw)·n)
//   dy += mult_y · Σ_c dout[c]·((I_sw − I_nw)·e + (I_se − I_ne)·w)
//   valid = 1 where 0 ≤ x_raw ≤ W−1 and 0 ≤ y_raw ≤ H−1, else 0 (no gradient).
// Non-finite coordinates count as outside: Zeros reads 0; Border clamps NaN and −∞ to 0 and +∞ to
// size − 1, with zero gradient either way.
//
// Shapes: image [N][H][W][C], coords [N][Ho][Wo][2], out [N][Ho][Wo][C], valid [N][Ho][Wo][1].
// Backward kernels ADD into dimage / dcoords (either may be null). The fast float kernels are bitwise
// independent of the OpenMP thread count; the image-gradient scatter is made deterministic by giving
// every work item a band of source rows that only it writes, visited in a fixed sample order (the span
// method for ordinary warps, the bucketed method for wide ones: see grid_sample.cpp and
// docs/derivations/grid-sample-backward.md). Its chunks are of SIMD width, so an AVX2 and an AVX-512
// build may differ in the last bits of dimage; the thread count never changes them. The *_ref templates are the plain loops
// the fast kernels are tested against, and what float64 tensors run on.
#include <cstdint>

namespace mondi::kernels {

enum class Padding { Border, Zeros };

struct SampleGeom {
  int N = 0, H = 0, W = 0, C = 0;  // source image
  int Ho = 0, Wo = 0;              // sampling grid / output
  Padding padding = Padding::Border;
  int64_t image_numel() const { return int64_t(N) * H * W * C; }
  int64_t coords_numel() const { return int64_t(N) * Ho * Wo * 2; }
  int64_t out_numel() const { return int64_t(N) * Ho * Wo * C; }
};

// Throws std::invalid_argument naming `what` for non-positive sizes.
void check_sample_geom(const SampleGeom& g, const char* what);

void grid_sample(const SampleGeom& g, const float* image, const float* coords, float* out, float* valid = nullptr);
void grid_sample_backward(const SampleGeom& g, const float* image, const float* coords, const float* dout,
                          float* dimage, float* dcoords);

template <class T>
void grid_sample_ref(const SampleGeom& g, const T* image, const T* coords, T* out, T* valid = nullptr);
template <class T>
void grid_sample_backward_ref(const SampleGeom& g, const T* image, const T* coords, const T* dout, T* dimage,
                              T* dcoords);

}  // namespace mondi::kernels
