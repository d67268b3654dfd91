#pragma once
// Calibrated backprojection (docs/reference-behaviour.md §Intrinsics, §Reconstruction) on NHWC buffers.
//
//   camera coordinates:  X[n][v][u] = K_n⁻¹ · [u, v, 1]ᵀ        u ∈ [0,w), v ∈ [0,h) integer pixel indices
//   backprojection:      xyz[n][v][u][c] = X[n][v][u][c] · z[n][v][u]
//   gradient:            dz[n][v][u] += Σ_c X[n][v][u][c] · dxyz[n][v][u][c]
//
// K is [N][3][3] row-major; K⁻¹ is the true 3×3 inverse of every sample, computed in double, and X is
// evaluated in double and rounded once to T. This is the one place camera coordinates are formed: the
// KB layers of the depth network (model/kb_encoder.cpp) use it through engine/ops_geometry.h.
// Shapes: z [N][h][w][1], X and xyz [N][h][w][3]. Backward kernels ADD into their outputs. Fast float kernels split work by (sample, row) and are bitwise independent of the OpenMP
// thread count; the *_ref templates are the plain loops they are tested against (and what float64
// tensors run on).
#include <cstdint>

namespace mondi::kernels {

// K⁻¹ of one 3×3 row-major matrix (cofactors over the determinant). Throws std::invalid_argument naming
// `what` if K is not finite or singular relative to its diagonal: |det K| ≤ 1e-12·(|K00|+|K11|+|K22|)³.
void invert3x3(const double* K, double* Kinv, const char* what = "invert3x3");

// Scale factors (sx, sy) applied to the intrinsics of a feature level of size h_l×w_l cut from an
// H×W input; (h_1, w_1) is the size of level 1.
//   correct (default):        (w_l/W, h_l/H)
//   reference_bug = true:     level 0 → (1, 1); every level ≥ 1 → (w_1/W, h_1/H)   (§Intrinsics: closure bug)
struct IntrinsicsScale {
  double sx = 1, sy = 1;
};
IntrinsicsScale intrinsics_scale(int level, int H, int W, int h_l, int w_l, int h_1, int w_1,
                                 bool reference_bug = false);

// K_out = K with fx, cx scaled by sx and fy, cy by sy (row 0 and row 1 except the skew entry K[0][1]
// stays; row 2 untouched), multiplied in T with the factors rounded to T (a float32 K times a float32
// scale, as the reference scales its intrinsics tensor). K and K_out are [N][3][3]; in-place allowed.
template <class T> void scale_intrinsics(int N, const T* K, IntrinsicsScale s, T* K_out);

void camera_coords(int N, int h, int w, const float* K, float* X);
void backproject(int N, int h, int w, const float* K, const float* z, float* xyz);
void backproject_backward(int N, int h, int w, const float* K, const float* dxyz, float* dz);

template <class T> void camera_coords_ref(int N, int h, int w, const T* K, T* X);
template <class T> void backproject_ref(int N, int h, int w, const T* K, const T* z, T* xyz);
template <class T> void backproject_backward_ref(int N, int h, int w, const T* K, const T* dxyz, T* dz);

}  // namespace mondi::kernels
