#pragma once
// Pose parametrisation and reprojection coordinates (docs/reference-behaviour.md §PoseNet, §Reconstruction) on NHWC buffers.
//
// Rodrigues (§PoseNet, the reference's exact expression): v = (r, t) ∈ R⁶, θ = ‖r‖₂, a = r/(θ + 1e-7),
//   R = cosθ·I + (1−cosθ)·a aᵀ + sinθ·[a]ₓ,   T = [[R, t], [0 0 0 1]]   (rotate, then translate).
//   Backward: dL/dv from dL/dT through that expression graph; dθ/dr = r/θ, taken as 0 at r = 0.
//
// Rigid reprojection (§Reconstruction): for depth d_t [N][H][W][1], intrinsics K [N][3][3], pose T_{t→τ} [N][4][4]
//   P = d·K⁻¹[u v 1]ᵀ,   Q = K·(R·P + t),   coords[n][v][u] = (Q_x, Q_y) / (Q_z + 1e-7)
//   in pixel units (x = column, y = row; [N][H][W][2]); no clamping of depth, no masking.
//   Backward, with e = dcoords and D = Q_z + 1e-7:
//     dQ = (e_x/D, e_y/D, −(e_x·Q_x + e_y·Q_y)/D²),  dd += dQ · (K R K⁻¹ [u v 1]ᵀ),
//     dR += Kᵀ·Σ_pixels dQ Pᵀ,  dt += Kᵀ·Σ_pixels dQ   (dT rows 0..2, columns 0..3; row 3 untouched).
//
// Stereo (§Reconstruction): disparity = −fb/d, coords = (u + disparity·(W−1)/W, v); fb is [N].
//   dd += e_x · fb·(W−1)/(W·d²). Guard: where d ≤ 0 (or not finite) the reference would divide by
//   zero (−∞ shift); here x = −2 (fully left of the image: border padding samples column 0 as the
//   reference's −∞ does, zeros padding gives 0) and the gradient to d is 0.
//
// Backward kernels ADD into their outputs (any output pointer may be null to skip it). Fast float
// kernels split work by (sample, row); the pose gradient is reduced per row in double and the rows are
// summed in a fixed order, so results are bitwise independent of the OpenMP thread count.
#include <cstdint>

namespace mondi::kernels {

constexpr double kProjectionEps = 1e-7;  // Q_z guard of the reference
constexpr double kAxisAngleEps = 1e-7;   // θ guard of the reference's axis normalisation

template <class T> void pose_from_axis_angle(int N, const T* v, T* pose);  // v [N][6] → pose [N][4][4]
template <class T> void pose_from_axis_angle_backward(int N, const T* v, const T* dpose, T* dv);

void reproject(int N, int H, int W, const float* depth, const float* K, const float* pose, float* coords);
void reproject_backward(int N, int H, int W, const float* depth, const float* K, const float* pose,
                        const float* dcoords, float* ddepth, float* dpose);
template <class T>
void reproject_ref(int N, int H, int W, const T* depth, const T* K, const T* pose, T* coords);
template <class T>
void reproject_backward_ref(int N, int H, int W, const T* depth, const T* K, const T* pose, const T* dcoords,
                            T* ddepth, T* dpose);

void stereo_coords(int N, int H, int W, const float* depth, const float* fb, float* coords);
void stereo_coords_backward(int N, int H, int W, const float* depth, const float* fb, const float* dcoords,
                            float* ddepth);
template <class T> void stereo_coords_ref(int N, int H, int W, const T* depth, const T* fb, T* coords);
template <class T>
void stereo_coords_backward_ref(int N, int H, int W, const T* depth, const T* fb, const T* dcoords, T* ddepth);

}  // namespace mondi::kernels
