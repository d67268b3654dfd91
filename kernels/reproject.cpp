#include "kernels/reproject.h"

#include <cmath>
#include <vector>

#include "kernels/backproject.h"

namespace mondi::kernels {

// ---------------------------------------------------------------------------------------------
// Rodrigues, in the reference's operation order (mondi:src/net_utils.py rot_from_axisangle).

template <class T> void pose_from_axis_angle(int N, const T* v, T* pose) {
  for (int n = 0; n < N; ++n) {
    const T* r = v + 6 * n;
    T* P = pose + 16 * n;
    const T angle = std::sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2]);
    const T den = angle + T(kAxisAngleEps);
    const T x = r[0] / den, y = r[1] / den, z = r[2] / den;
    const T ca = std::cos(angle), sa = std::sin(angle), C = T(1) - ca;
    const T xs = x * sa, ys = y * sa, zs = z * sa;
    const T xC = x * C, yC = y * C, zC = z * C;
    const T xyC = x * yC, yzC = y * zC, zxC = z * xC;
    P[0] = x * xC + ca, P[1] = xyC - zs, P[2] = zxC + ys, P[3] = r[3];
    P[4] = xyC + zs, P[5] = y * yC + ca, P[6] = yzC - xs, P[7] = r[4];
    P[8] = zxC - ys, P[9] = yzC + xs, P[10] = z * zC + ca, P[11] = r[5];
    P[12] = 0, P[13] = 0, P[14] = 0, P[15] = 1;
  }
}

// Reverse mode through the graph above, node by node.
template <class T> void pose_from_axis_angle_backward(int N, const T* v, const T* dpose, T* dv) {
  for (int n = 0; n < N; ++n) {
    const T* r = v + 6 * n;
    const T* G = dpose + 16 * n;
    T* g = dv + 6 * n;
    const T angle = std::sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2]);
    const T den = angle + T(kAxisAngleEps);
    const T x = r[0] / den, y = r[1] / den, z = r[2] / den;
    const T ca = std::cos(angle), sa = std::sin(angle), C = T(1) - ca;
    const T xC = x * C, yC = y * C, zC = z * C;

    const T g_xyC = G[1] + G[4], g_yzC = G[6] + G[9], g_zxC = G[2] + G[8];
    const T g_xs = G[9] - G[6], g_ys = G[2] - G[8], g_zs = G[4] - G[1];
    const T g_xC = x * G[0] + z * g_zxC;
    const T g_yC = y * G[5] + x * g_xyC;
    const T g_zC = z * G[10] + y * g_yzC;
    const T g_x = xC * G[0] + yC * g_xyC + sa * g_xs + C * g_xC;
    const T g_y = yC * G[5] + zC * g_yzC + sa * g_ys + C * g_yC;
    const T g_z = zC * G[10] + xC * g_zxC + sa * g_zs + C * g_zC;
    const T g_sa = x * g_xs + y * g_ys + z * g_zs;
    const T g_C = x * g_xC + y * g_yC + z * g_zC;
    const T g_ca = (G[0] + G[5] + G[10]) - g_C;
    T g_angle = -sa * g_ca + ca * g_sa;
    g_angle -= (g_x * r[0] + g_y * r[1] + g_z * r[2]) / (den * den);
    const T dnorm = angle > T(0) ? g_angle / angle : T(0);
    g[0] += g_x / den + dnorm * r[0];
    g[1] += g_y / den + dnorm * r[1];
    g[2] += g_z / den + dnorm * r[2];
    g[3] += G[3], g[4] += G[7], g[5] += G[11];
  }
}

// ---------------------------------------------------------------------------------------------
// Rigid reprojection.

namespace {

template <class T> void inverse_of(const T* K, double* Kinv) {
  double k[9];
  for (int j = 0; j < 9; ++j) k[j] = double(K[j]);
  invert3x3(k, Kinv, "reproject");
}

// A = K·R and b = K·t: the first three rows of K̃·T in the reference.
template <class T> void compose_KT(const T* K, const T* pose, T* A, T* b) {
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j)
      A[3 * i + j] = K[3 * i] * pose[j] + K[3 * i + 1] * pose[4 + j] + K[3 * i + 2] * pose[8 + j];
    b[i] = K[3 * i] * pose[3] + K[3 * i + 1] * pose[7] + K[3 * i + 2] * pose[11];
  }
}

// Per-sample constants of the fast kernels: Q = d·(M·[u v 1]ᵀ) + b with M = K R K⁻¹ (in double).
struct RigidMap {
  float M[9], b[3];
  double Kinv[9];
};

RigidMap rigid_map(const float* K, const float* pose) {
  RigidMap m;
  inverse_of(K, m.Kinv);
  double A[9], b[3], Kd[9], Pd[16];
  for (int j = 0; j < 9; ++j) Kd[j] = K[j];
  for (int j = 0; j < 16; ++j) Pd[j] = pose[j];
  compose_KT(Kd, Pd, A, b);
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j)
      m.M[3 * i + j] = float(A[3 * i] * m.Kinv[j] + A[3 * i + 1] * m.Kinv[3 + j] + A[3 * i + 2] * m.Kinv[6 + j]);
    m.b[i] = float(b[i]);
  }
  return m;
}

}  // namespace

template <class T>
void reproject_ref(int N, int H, int W, const T* depth, const T* K, const T* pose, T* coords) {
  for (int n = 0; n < N; ++n) {
    double Kinv_d[9];
    inverse_of(K + 9 * n, Kinv_d);
    T Ki[9], A[9], b[3];
    for (int j = 0; j < 9; ++j) Ki[j] = T(Kinv_d[j]);
    compose_KT(K + 9 * n, pose + 16 * n, A, b);
    for (int v = 0; v < H; ++v)
      for (int u = 0; u < W; ++u) {
        const int64_t p = (int64_t(n) * H + v) * W + u;
        T P[3], Q[3];
        for (int c = 0; c < 3; ++c) P[c] = ((Ki[3 * c] * T(u) + Ki[3 * c + 1] * T(v)) + Ki[3 * c + 2]) * depth[p];
        for (int c = 0; c < 3; ++c) Q[c] = A[3 * c] * P[0] + A[3 * c + 1] * P[1] + A[3 * c + 2] * P[2] + b[c];
        const T D = Q[2] + T(kProjectionEps);
        coords[2 * p] = Q[0] / D;
        coords[2 * p + 1] = Q[1] / D;
      }
  }
}

template <class T>
void reproject_backward_ref(int N, int H, int W, const T* depth, const T* K, const T* pose, const T* dcoords,
                            T* ddepth, T* dpose) {
  for (int n = 0; n < N; ++n) {
    double Kinv_d[9];
    inverse_of(K + 9 * n, Kinv_d);
    const T* Kn = K + 9 * n;
    const T* Rt = pose + 16 * n;
    T Ki[9], A[9], b[3];
    for (int j = 0; j < 9; ++j) Ki[j] = T(Kinv_d[j]);
    compose_KT(Kn, Rt, A, b);
    T S[9] = {}, s[3] = {};  // S = Σ dQ Pᵀ, s = Σ dQ
    for (int v = 0; v < H; ++v)
      for (int u = 0; u < W; ++u) {
        const int64_t p = (int64_t(n) * H + v) * W + u;
        T X[3], P[3], Q[3];
        for (int c = 0; c < 3; ++c) {
          X[c] = (Ki[3 * c] * T(u) + Ki[3 * c + 1] * T(v)) + Ki[3 * c + 2];
          P[c] = X[c] * depth[p];
        }
        for (int c = 0; c < 3; ++c) Q[c] = A[3 * c] * P[0] + A[3 * c + 1] * P[1] + A[3 * c + 2] * P[2] + b[c];
        const T D = Q[2] + T(kProjectionEps);
        const T ex = dcoords[2 * p], ey = dcoords[2 * p + 1];
        const T dQ[3] = {ex / D, ey / D, -(ex * Q[0] + ey * Q[1]) / (D * D)};
        if (ddepth) {
          T g = 0;  // dd = dQ · A · X
          for (int c = 0; c < 3; ++c) g += dQ[c] * (A[3 * c] * X[0] + A[3 * c + 1] * X[1] + A[3 * c + 2] * X[2]);
          ddepth[p] += g;
        }
        for (int i = 0; i < 3; ++i) {
          for (int j = 0; j < 3; ++j) S[3 * i + j] += dQ[i] * P[j];
          s[i] += dQ[i];
        }
      }
    if (dpose) {
      T* G = dpose + 16 * n;
      for (int k = 0; k < 3; ++k) {
        for (int j = 0; j < 3; ++j) G[4 * k + j] += Kn[k] * S[j] + Kn[3 + k] * S[3 + j] + Kn[6 + k] * S[6 + j];
        G[4 * k + 3] += Kn[k] * s[0] + Kn[3 + k] * s[1] + Kn[6 + k] * s[2];
      }
    }
  }
}

void reproject(int N, int H, int W, const float* depth, const float* K, const float* pose, float* coords) {
  if (N <= 0 || H <= 0 || W <= 0) return;
  std::vector<RigidMap> maps(N);
  for (int n = 0; n < N; ++n) maps[n] = rigid_map(K + 9 * n, pose + 16 * n);
  const int64_t rows = int64_t(N) * H;
  const float eps = float(kProjectionEps);
#pragma omp parallel for schedule(static)
  for (int64_t r = 0; r < rows; ++r) {
    const RigidMap& m = maps[r / H];
    const float fv = float(r % H);
    const float* d = depth + r * W;
    float* o = coords + 2 * r * W;
    const float c0 = m.M[1] * fv + m.M[2], c1 = m.M[4] * fv + m.M[5], c2 = m.M[7] * fv + m.M[8];
    const float M0 = m.M[0], M3 = m.M[3], M6 = m.M[6], b0 = m.b[0], b1 = m.b[1], b2 = m.b[2];
#pragma omp simd
    for (int u = 0; u < W; ++u) {
      const float fu = float(u);
      const float qx = d[u] * (M0 * fu + c0) + b0;
      const float qy = d[u] * (M3 * fu + c1) + b1;
      const float D = (d[u] * (M6 * fu + c2) + b2) + eps;
      o[2 * u] = qx / D;
      o[2 * u + 1] = qy / D;
    }
  }
}

void reproject_backward(int N, int H, int W, const float* depth, const float* K, const float* pose,
                        const float* dcoords, float* ddepth, float* dpose) {
  if (N <= 0 || H <= 0 || W <= 0 || (!ddepth && !dpose)) return;
  std::vector<RigidMap> maps(N);
  for (int n = 0; n < N; ++n) maps[n] = rigid_map(K + 9 * n, pose + 16 * n);
  const int64_t rows = int64_t(N) * H;
  // Per row: Σ_u e_i·u, Σ_u e_i, Σ_u dQ_i with e = dQ·d, so that Σ dQ Pᵀ = Σ e (K⁻¹[u v 1]ᵀ)ᵀ.
  std::vector<double> part(dpose ? rows * 9 : 0);
  const float eps = float(kProjectionEps);
#pragma omp parallel for schedule(static)
  for (int64_t r = 0; r < rows; ++r) {
    const RigidMap& m = maps[r / H];
    const float fv = float(r % H);
    const float* d = depth + r * W;
    const float* e = dcoords + 2 * r * W;
    const float c0 = m.M[1] * fv + m.M[2], c1 = m.M[4] * fv + m.M[5], c2 = m.M[7] * fv + m.M[8];
    const float M0 = m.M[0], M3 = m.M[3], M6 = m.M[6], b0 = m.b[0], b1 = m.b[1], b2 = m.b[2];
    double eu0 = 0, eu1 = 0, eu2 = 0, e0 = 0, e1 = 0, e2 = 0, q0 = 0, q1 = 0, q2 = 0;
    float* dd = ddepth ? ddepth + r * W : nullptr;
#pragma omp simd reduction(+ : eu0, eu1, eu2, e0, e1, e2, q0, q1, q2)
    for (int u = 0; u < W; ++u) {
      const float fu = float(u);
      const float mx = M0 * fu + c0, my = M3 * fu + c1, mz = M6 * fu + c2;
      const float qx = d[u] * mx + b0, qy = d[u] * my + b1;
      const float D = (d[u] * mz + b2) + eps;
      const float ex = e[2 * u], ey = e[2 * u + 1];
      const float gx = ex / D, gy = ey / D, gz = -(ex * qx + ey * qy) / (D * D);
      if (dd) dd[u] += gx * mx + gy * my + gz * mz;
      const double wx = double(gx) * d[u], wy = double(gy) * d[u], wz = double(gz) * d[u];
      eu0 += wx * fu, eu1 += wy * fu, eu2 += wz * fu;
      e0 += wx, e1 += wy, e2 += wz;
      q0 += gx, q1 += gy, q2 += gz;
    }
    if (dpose) {
      double* pr = part.data() + 9 * r;
      pr[0] = eu0, pr[1] = eu1, pr[2] = eu2, pr[3] = e0, pr[4] = e1, pr[5] = e2, pr[6] = q0, pr[7] = q1, pr[8] = q2;
    }
  }
  if (!dpose) return;
  for (int n = 0; n < N; ++n) {
    double Eu[3] = {}, Ev[3] = {}, E[3] = {}, s[3] = {};
    for (int v = 0; v < H; ++v) {
      const double* pr = part.data() + 9 * (int64_t(n) * H + v);
      for (int i = 0; i < 3; ++i) {
        Eu[i] += pr[i];
        Ev[i] += pr[3 + i] * v;
        E[i] += pr[3 + i];
        s[i] += pr[6 + i];
      }
    }
    const double* Ki = maps[n].Kinv;
    double S[9];  // S_ij = Σ dQ_i P_j = Ki_j0·Eu_i + Ki_j1·Ev_i + Ki_j2·E_i
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) S[3 * i + j] = Ki[3 * j] * Eu[i] + Ki[3 * j + 1] * Ev[i] + Ki[3 * j + 2] * E[i];
    const float* Kn = K + 9 * n;
    float* G = dpose + 16 * n;
    for (int k = 0; k < 3; ++k) {
      for (int j = 0; j < 3; ++j)
        G[4 * k + j] += float(Kn[k] * S[j] + Kn[3 + k] * S[3 + j] + Kn[6 + k] * S[6 + j]);
      G[4 * k + 3] += float(Kn[k] * s[0] + Kn[3 + k] * s[1] + Kn[6 + k] * s[2]);
    }
  }
}

// ---------------------------------------------------------------------------------------------
// Stereo: x = u − k/d with k = fb·(W−1)/W.

namespace {
template <class T> inline bool usable_depth(T d) { return d > T(0) && std::isfinite(d); }
constexpr double kStereoOutside = -2.0;
}  // namespace

template <class T> void stereo_coords_ref(int N, int H, int W, const T* depth, const T* fb, T* coords) {
  for (int n = 0; n < N; ++n) {
    const T k = T(double(fb[n]) * (W - 1) / W);
    for (int v = 0; v < H; ++v)
      for (int u = 0; u < W; ++u) {
        const int64_t p = (int64_t(n) * H + v) * W + u;
        const T d = depth[p];
        coords[2 * p] = usable_depth(d) ? T(u) - k / d : T(kStereoOutside);
        coords[2 * p + 1] = T(v);
      }
  }
}

template <class T>
void stereo_coords_backward_ref(int N, int H, int W, const T* depth, const T* fb, const T* dcoords, T* ddepth) {
  for (int n = 0; n < N; ++n) {
    const T k = T(double(fb[n]) * (W - 1) / W);
    for (int64_t p = int64_t(n) * H * W; p < int64_t(n + 1) * H * W; ++p) {
      const T d = depth[p];
      if (usable_depth(d)) ddepth[p] += dcoords[2 * p] * (k / (d * d));
    }
  }
}

void stereo_coords(int N, int H, int W, const float* depth, const float* fb, float* coords) {
  const int64_t rows = int64_t(N) * H;
#pragma omp parallel for schedule(static)
  for (int64_t r = 0; r < rows; ++r) {
    const float k = float(double(fb[r / H]) * (W - 1) / W);
    const float fv = float(r % H);
    const float* d = depth + r * W;
    float* o = coords + 2 * r * W;
    for (int u = 0; u < W; ++u) {
      o[2 * u] = usable_depth(d[u]) ? float(u) - k / d[u] : float(kStereoOutside);
      o[2 * u + 1] = fv;
    }
  }
}

void stereo_coords_backward(int N, int H, int W, const float* depth, const float* fb, const float* dcoords,
                            float* ddepth) {
  const int64_t rows = int64_t(N) * H;
#pragma omp parallel for schedule(static)
  for (int64_t r = 0; r < rows; ++r) {
    const float k = float(double(fb[r / H]) * (W - 1) / W);
    const float* d = depth + r * W;
    const float* e = dcoords + 2 * r * W;
    float* g = ddepth + r * W;
    for (int u = 0; u < W; ++u)
      if (usable_depth(d[u])) g[u] += e[2 * u] * (k / (d[u] * d[u]));
  }
}

#define MONDI_INSTANTIATE(T)                                                                                   \
  template void pose_from_axis_angle<T>(int, const T*, T*);                                                     \
  template void pose_from_axis_angle_backward<T>(int, const T*, const T*, T*);                                  \
  template void reproject_ref<T>(int, int, int, const T*, const T*, const T*, T*);                              \
  template void reproject_backward_ref<T>(int, int, int, const T*, const T*, const T*, const T*, T*, T*);       \
  template void stereo_coords_ref<T>(int, int, int, const T*, const T*, T*);                                    \
  template void stereo_coords_backward_ref<T>(int, int, int, const T*, const T*, const T*, T*);
MONDI_INSTANTIATE(float)
MONDI_INSTANTIATE(double)
#undef MONDI_INSTANTIATE

}  // namespace mondi::kernels
