#include "kernels/ssim.h"

#include <xsimd/xsimd.hpp>

#include <algorithm>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

namespace mondi::kernels {
namespace {

using fbatch = xsimd::batch<float, xsimd::default_arch>;
constexpr int kLanes = int(fbatch::size);
constexpr int kBandRows = 32;

void check_dims(const char* what, int N, int H, int W, int C) {
  if (N < 1 || C < 1 || H < 2 || W < 2)
    throw std::invalid_argument(std::string(what) + ": need N, C >= 1 and H, W >= 2 for reflection padding, got N" +
                                std::to_string(N) + " " + std::to_string(H) + "x" + std::to_string(W) + " C" +
                                std::to_string(C));
}

inline int reflect(int i, int n) { return i < 0 ? -i : (i >= n ? 2 * n - 2 - i : i); }

// SSIM from the five box means; also returns the factors A, B, P, D of the module comment.
// V is a scalar (float, double) or an xsimd batch; T its element type.
template <class V, class T>
inline V ssim_from_means(V mx, V my, V exx, V eyy, V exy, V& A, V& B, V& P, V& D) {
  const V two = V(T(2)), c1 = V(T(kSsimC1)), c2 = V(T(kSsimC2));
  V mxy = mx * my;
  A = two * mxy + c1;
  B = two * (exy - mxy) + c2;
  P = mx * mx + my * my + c1;
  D = (exx - mx * mx) + (eyy - my * my) + c2;
  return (A * B) / (P * D);
}

// Backward coefficients (∂L/∂μx, ∂L/∂μy, ∂L/∂Exx = ∂L/∂Eyy, ∂L/∂Exy) for g = ∂L/∂SSIM.
template <class V, class T>
inline void ssim_coefficients(V g, V mx, V my, V s, V A, V B, V P, V D, V& ca, V& cb, V& cc, V& cd) {
  const V two = V(T(2));
  V k = g * two / (P * D);
  V bma = B - A, dmp = D - P;
  ca = k * (my * bma - s * mx * dmp);
  cb = k * (mx * bma - s * my * dmp);
  cc = -(g * s / D);
  cd = k * A;
}

template <class T>
inline T score_of(T s, SsimScore mode, int C) {
  if (mode == SsimScore::ReferenceClampedSum) return std::clamp((T(1) - s) / T(2), T(0), T(1));
  return (T(1) - s) / T(C);
}

template <class T>
inline T dscore_dssim(T s, T ds, SsimScore mode, int C) {
  if (mode == SsimScore::ReferenceClampedSum) {
    T t = (T(1) - s) / T(2);
    return (t >= T(0) && t <= T(1)) ? -ds / T(2) : T(0);
  }
  return -ds / T(C);
}

// ---------------------------------------------------------------------------------------------------
// Fast kernels: per (image, band) streaming over rows with ring buffers of three rows.

// Horizontal 3-tap sums (reflected at both ends) of x, y, x², y², xy along one NHWC row of
// L = W·C values; `out` holds five rows of L.
void horizontal_sums(const float* xr, const float* yr, int W, int C, float* out) {
  const int L = W * C;
  float *sx = out, *sy = out + L, *sxx = out + 2 * L, *syy = out + 3 * L, *sxy = out + 4 * L;
  auto scalar = [&](int i, int il, int ir) {
    float xl = xr[il], xc = xr[i], xq = xr[ir], yl = yr[il], yc = yr[i], yq = yr[ir];
    sx[i] = xl + xc + xq;
    sy[i] = yl + yc + yq;
    sxx[i] = xl * xl + xc * xc + xq * xq;
    syy[i] = yl * yl + yc * yc + yq * yq;
    sxy[i] = xl * yl + xc * yc + xq * yq;
  };
  for (int i = 0; i < C; ++i) scalar(i, i + C, i + C);
  int i = C;
  for (; i + kLanes <= L - C; i += kLanes) {
    fbatch xl = fbatch::load_unaligned(xr + i - C), xc = fbatch::load_unaligned(xr + i),
           xq = fbatch::load_unaligned(xr + i + C);
    fbatch yl = fbatch::load_unaligned(yr + i - C), yc = fbatch::load_unaligned(yr + i),
           yq = fbatch::load_unaligned(yr + i + C);
    (xl + xc + xq).store_unaligned(sx + i);
    (yl + yc + yq).store_unaligned(sy + i);
    (xl * xl + xc * xc + xq * xq).store_unaligned(sxx + i);
    (yl * yl + yc * yc + yq * yq).store_unaligned(syy + i);
    (xl * yl + xc * yc + xq * yq).store_unaligned(sxy + i);
  }
  for (; i < L - C; ++i) scalar(i, i - C, i + C);
  for (i = std::max(C, L - C); i < L; ++i) scalar(i, i - C, i - C);
}

// A ring of three row buffers keyed by row index (rows v-1, v, v+1 never collide modulo 3).
struct RowRing {
  float* slot[3];
  int tag[3] = {-1, -1, -1};
  template <class Fill>
  const float* get(int row, Fill&& fill) {
    int k = row % 3;
    if (tag[k] != row) {
      fill(row, slot[k]);
      tag[k] = row;
    }
    return slot[k];
  }
  void reset() { tag[0] = tag[1] = tag[2] = -1; }
};

struct SsimWorkspace {
  std::vector<float> buf;
  RowRing hs, coef;
  float *tmp, *vert;
  SsimWorkspace(int L, bool backward) : buf(std::size_t(L) * (15 + (backward ? 12 + 4 : 0) + 1)) {
    float* p = buf.data();
    for (auto& s : hs.slot) s = p, p += 5 * L;
    if (backward) {
      for (auto& s : coef.slot) s = p, p += 4 * L;
      vert = p, p += 4 * L;
    }
    tmp = p;
  }
};

// Box means of row v from the three horizontal-sum rows; calls f(i, mx, my, exx, eyy, exy) per lane block
// (vector) and fs(i, ...) per scalar element.
template <class FV, class FS>
void for_means(const float* a, const float* b, const float* c, int L, FV&& fv, FS&& fs) {
  const float inv9 = 1.0f / 9.0f;
  int i = 0;
  const fbatch vinv9(inv9);
  for (; i + kLanes <= L; i += kLanes) {
    fbatch m[5];
    for (int k = 0; k < 5; ++k)
      m[k] = (fbatch::load_unaligned(a + k * L + i) + fbatch::load_unaligned(b + k * L + i) +
              fbatch::load_unaligned(c + k * L + i)) *
             vinv9;
    fv(i, m[0], m[1], m[2], m[3], m[4]);
  }
  for (; i < L; ++i) {
    float m[5];
    for (int k = 0; k < 5; ++k) m[k] = (a[k * L + i] + b[k * L + i] + c[k * L + i]) * inv9;
    fs(i, m[0], m[1], m[2], m[3], m[4]);
  }
}

}  // namespace

void ssim_residual_forward(int N, int H, int W, int C, const float* x, const float* y, float* s, SsimScore mode) {
  check_dims("ssim_residual_forward", N, H, W, C);
  const int L = W * C;
  const int bands = (H + kBandRows - 1) / kBandRows;
  const int64_t units = int64_t(N) * bands;
  const bool clamped = mode == SsimScore::ReferenceClampedSum;
#pragma omp parallel
  {
    SsimWorkspace ws(L, false);
#pragma omp for schedule(static)
    for (int64_t u = 0; u < units; ++u) {
      const int n = int(u / bands), r0 = int(u % bands) * kBandRows, r1 = std::min(H, r0 + kBandRows);
      const float* xn = x + int64_t(n) * H * L;
      const float* yn = y + int64_t(n) * H * L;
      auto fill = [&](int row, float* out) { horizontal_sums(xn + int64_t(row) * L, yn + int64_t(row) * L, W, C, out); };
      ws.hs.reset();
      for (int v = r0; v < r1; ++v) {
        const float* ha = ws.hs.get(reflect(v - 1, H), fill);
        const float* hb = ws.hs.get(v, fill);
        const float* hc = ws.hs.get(reflect(v + 1, H), fill);
        float* t = ws.tmp;
        const fbatch one(1.0f), half(0.5f), zero(0.0f), invc(1.0f / float(C));
        for_means(
            ha, hb, hc, L,
            [&](int i, fbatch mx, fbatch my, fbatch exx, fbatch eyy, fbatch exy) {
              fbatch A, B, P, D;
              fbatch ss = ssim_from_means<fbatch, float>(mx, my, exx, eyy, exy, A, B, P, D);
              fbatch sc = clamped ? xsimd::min(xsimd::max((one - ss) * half, zero), one) : (one - ss) * invc;
              sc.store_unaligned(t + i);
            },
            [&](int i, float mx, float my, float exx, float eyy, float exy) {
              float A, B, P, D;
              float ss = ssim_from_means<float, float>(mx, my, exx, eyy, exy, A, B, P, D);
              t[i] = clamped ? std::min(std::max((1.0f - ss) * 0.5f, 0.0f), 1.0f) : (1.0f - ss) * (1.0f / float(C));
            });
        float* sr = s + (int64_t(n) * H + v) * W;
        for (int w = 0; w < W; ++w) {
          float acc = t[w * C];
          for (int c = 1; c < C; ++c) acc += t[w * C + c];
          sr[w] = acc;
        }
      }
    }
  }
}

void ssim_residual_backward(int N, int H, int W, int C, const float* x, const float* y, const float* ds, float* dx,
                            float* dy, SsimScore mode) {
  check_dims("ssim_residual_backward", N, H, W, C);
  if (!dx && !dy) return;
  const int L = W * C;
  const int bands = (H + kBandRows - 1) / kBandRows;
  const int64_t units = int64_t(N) * bands;
  const bool clamped = mode == SsimScore::ReferenceClampedSum;
#pragma omp parallel
  {
    SsimWorkspace ws(L, true);
#pragma omp for schedule(static)
    for (int64_t u = 0; u < units; ++u) {
      const int n = int(u / bands), r0 = int(u % bands) * kBandRows, r1 = std::min(H, r0 + kBandRows);
      const float* xn = x + int64_t(n) * H * L;
      const float* yn = y + int64_t(n) * H * L;
      const float* dsn = ds + int64_t(n) * H * W;
      auto fill_hs = [&](int row, float* out) {
        horizontal_sums(xn + int64_t(row) * L, yn + int64_t(row) * L, W, C, out);
      };
      // Coefficient rows (∂L/∂μx, ∂L/∂μy, ∂L/∂Exx, ∂L/∂Exy) · 1/9 for output row v.
      auto fill_coef = [&](int v, float* out) {
        const float* ha = ws.hs.get(reflect(v - 1, H), fill_hs);
        const float* hb = ws.hs.get(v, fill_hs);
        const float* hc = ws.hs.get(reflect(v + 1, H), fill_hs);
        float* g = ws.tmp;
        const float* dr = dsn + int64_t(v) * W;
        for (int w = 0; w < W; ++w)
          for (int c = 0; c < C; ++c) g[w * C + c] = dr[w];
        float *ca = out, *cb = out + L, *cc = out + 2 * L, *cd = out + 3 * L;
        const float inv9 = 1.0f / 9.0f;
        const fbatch one(1.0f), half(0.5f), zero(0.0f), vinv9(inv9), gscale(clamped ? -0.5f : -1.0f / float(C));
        for_means(
            ha, hb, hc, L,
            [&](int i, fbatch mx, fbatch my, fbatch exx, fbatch eyy, fbatch exy) {
              fbatch A, B, P, D;
              fbatch ss = ssim_from_means<fbatch, float>(mx, my, exx, eyy, exy, A, B, P, D);
              fbatch gs = fbatch::load_unaligned(g + i) * gscale;
              if (clamped) {
                fbatch t = (one - ss) * half;
                gs = xsimd::select((t >= zero) & (t <= one), gs, zero);
              }
              fbatch a, b, c2, d;
              ssim_coefficients<fbatch, float>(gs, mx, my, ss, A, B, P, D, a, b, c2, d);
              (a * vinv9).store_unaligned(ca + i);
              (b * vinv9).store_unaligned(cb + i);
              (c2 * vinv9).store_unaligned(cc + i);
              (d * vinv9).store_unaligned(cd + i);
            },
            [&](int i, float mx, float my, float exx, float eyy, float exy) {
              float A, B, P, D;
              float ss = ssim_from_means<float, float>(mx, my, exx, eyy, exy, A, B, P, D);
              float gs = g[i] * (clamped ? -0.5f : -1.0f / float(C));
              if (clamped) {
                float t = (1.0f - ss) * 0.5f;
                if (!(t >= 0.0f && t <= 1.0f)) gs = 0.0f;
              }
              float a, b, c2, d;
              ssim_coefficients<float, float>(gs, mx, my, ss, A, B, P, D, a, b, c2, d);
              ca[i] = a * inv9;
              cb[i] = b * inv9;
              cc[i] = c2 * inv9;
              cd[i] = d * inv9;
            });
      };
      ws.hs.reset();
      ws.coef.reset();
      for (int q = r0; q < r1; ++q) {
        // Transposed vertical tap weights: the mirrored window counts row 0 twice for q = 1, row H-1 twice
        // for q = H-2.
        const float wu = float((q >= 1) + (q == 1)), wd = float((q <= H - 2) + (q == H - 2));
        const float* up = q >= 1 ? ws.coef.get(q - 1, fill_coef) : nullptr;
        const float* mid = ws.coef.get(q, fill_coef);
        const float* dn = q <= H - 2 ? ws.coef.get(q + 1, fill_coef) : nullptr;
        float* V = ws.vert;
        for (int i = 0; i < 4 * L; ++i) {
          float acc = mid[i];
          if (up) acc = up[i] * wu + acc;
          if (dn) acc = acc + dn[i] * wd;
          V[i] = acc;
        }
        const float *Va = V, *Vb = V + L, *Vc = V + 2 * L, *Vd = V + 3 * L;
        const int64_t off = (int64_t(n) * H + q) * L;
        const float* xr = x + off;
        const float* yr = y + off;
        float* dxr = dx ? dx + off : nullptr;
        float* dyr = dy ? dy + off : nullptr;
        auto scalar = [&](int i) {
          const int w = i / C;
          const float wl = float((w >= 1) + (w == 1)), wr = float((w <= W - 2) + (w == W - 2));
          auto tr = [&](const float* Vk) {
            float acc = Vk[i];
            if (w >= 1) acc = Vk[i - C] * wl + acc;
            if (w <= W - 2) acc = acc + Vk[i + C] * wr;
            return acc;
          };
          float ta = tr(Va), tb = tr(Vb), tc = tr(Vc), td = tr(Vd);
          if (dxr) dxr[i] += ta + 2.0f * xr[i] * tc + yr[i] * td;
          if (dyr) dyr[i] += tb + 2.0f * yr[i] * tc + xr[i] * td;
        };
        const int lo = std::min(L, 2 * C), hi = std::max(lo, (W - 2) * C);
        for (int i = 0; i < lo; ++i) scalar(i);
        int i = lo;
        const fbatch two(2.0f);
        for (; i + kLanes <= hi; i += kLanes) {
          auto tr = [&](const float* Vk) {
            return fbatch::load_unaligned(Vk + i - C) + fbatch::load_unaligned(Vk + i) +
                   fbatch::load_unaligned(Vk + i + C);
          };
          fbatch ta = tr(Va), tb = tr(Vb), tc = tr(Vc), td = tr(Vd);
          fbatch xv = fbatch::load_unaligned(xr + i), yv = fbatch::load_unaligned(yr + i);
          if (dxr) (fbatch::load_unaligned(dxr + i) + (ta + two * xv * tc + yv * td)).store_unaligned(dxr + i);
          if (dyr) (fbatch::load_unaligned(dyr + i) + (tb + two * yv * tc + xv * td)).store_unaligned(dyr + i);
        }
        for (; i < L; ++i) scalar(i);
      }
    }
  }
}

// ---------------------------------------------------------------------------------------------------
// Reference kernels: direct 3x3 windows with explicit reflection; the backward scatters serially.

template <class T>
void ssim_residual_forward_ref(int N, int H, int W, int C, const T* x, const T* y, T* s, SsimScore mode) {
  check_dims("ssim_residual_forward_ref", N, H, W, C);
  for (int n = 0; n < N; ++n)
    for (int v = 0; v < H; ++v)
      for (int u = 0; u < W; ++u) {
        T acc = 0;
        for (int c = 0; c < C; ++c) {
          T m[5] = {0, 0, 0, 0, 0};
          for (int dv = -1; dv <= 1; ++dv)
            for (int du = -1; du <= 1; ++du) {
              int64_t q = ((int64_t(n) * H + reflect(v + dv, H)) * W + reflect(u + du, W)) * C + c;
              T a = x[q], b = y[q];
              m[0] += a, m[1] += b, m[2] += a * a, m[3] += b * b, m[4] += a * b;
            }
          for (T& mk : m) mk /= T(9);
          T A, B, P, D;
          T ss = ssim_from_means<T, T>(m[0], m[1], m[2], m[3], m[4], A, B, P, D);
          acc += score_of(ss, mode, C);
        }
        s[(int64_t(n) * H + v) * W + u] = acc;
      }
}

template <class T>
void ssim_residual_backward_ref(int N, int H, int W, int C, const T* x, const T* y, const T* ds, T* dx, T* dy,
                                SsimScore mode) {
  check_dims("ssim_residual_backward_ref", N, H, W, C);
  for (int n = 0; n < N; ++n)
    for (int v = 0; v < H; ++v)
      for (int u = 0; u < W; ++u)
        for (int c = 0; c < C; ++c) {
          int64_t taps[9];
          T m[5] = {0, 0, 0, 0, 0};
          int k = 0;
          for (int dv = -1; dv <= 1; ++dv)
            for (int du = -1; du <= 1; ++du) {
              int64_t q = ((int64_t(n) * H + reflect(v + dv, H)) * W + reflect(u + du, W)) * C + c;
              taps[k++] = q;
              T a = x[q], b = y[q];
              m[0] += a, m[1] += b, m[2] += a * a, m[3] += b * b, m[4] += a * b;
            }
          for (T& mk : m) mk /= T(9);
          T A, B, P, D;
          T ss = ssim_from_means<T, T>(m[0], m[1], m[2], m[3], m[4], A, B, P, D);
          T g = dscore_dssim(ss, ds[(int64_t(n) * H + v) * W + u], mode, C);
          T ca, cb, cc, cd;
          ssim_coefficients<T, T>(g, m[0], m[1], ss, A, B, P, D, ca, cb, cc, cd);
          for (int64_t q : taps) {
            if (dx) dx[q] += (ca + T(2) * x[q] * cc + y[q] * cd) / T(9);
            if (dy) dy[q] += (cb + T(2) * y[q] * cc + x[q] * cd) / T(9);
          }
        }
}

template void ssim_residual_forward_ref<float>(int, int, int, int, const float*, const float*, float*, SsimScore);
template void ssim_residual_forward_ref<double>(int, int, int, int, const double*, const double*, double*, SsimScore);
template void ssim_residual_backward_ref<float>(int, int, int, int, const float*, const float*, const float*, float*,
                                                float*, SsimScore);
template void ssim_residual_backward_ref<double>(int, int, int, int, const double*, const double*, const double*,
                                                 double*, double*, SsimScore);

}  // namespace mondi::kernels
