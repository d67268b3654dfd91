#include "kernels/pool.h"

#include <xsimd/xsimd.hpp>

#include <algorithm>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

namespace mondi::kernels {
namespace {

using fbatch = xsimd::batch<float, xsimd::default_arch>;
constexpr int kLanes = int(fbatch::size);
constexpr int kBandRows = 32;
static_assert(kBandRows % kLanes == 0, "band rows must fill whole vectors");
constexpr float kNegInf = -std::numeric_limits<float>::infinity();
// Source index of out-of-image samples: loses every tie against a real pixel (indices < 2^24).
constexpr float kOutside = 16777216.0f;

void check_pool(const char* what, int N, int H, int W, int C, int s) {
  if (N < 1 || H < 1 || W < 1 || C < 1)
    throw std::invalid_argument(std::string(what) + ": every dimension must be >= 1");
  if (s < 1 || s % 2 == 0)
    throw std::invalid_argument(std::string(what) + ": window size must be odd and >= 1, got " + std::to_string(s));
  if (int64_t(H) * W >= (int64_t(1) << 24))
    throw std::invalid_argument(std::string(what) + ": image of " + std::to_string(H) + "x" + std::to_string(W) +
                                " pixels too large (H*W must be < 2^24)");
}

// a beats b: larger key, or equal key and earlier source in row-major order.
inline bool better(float av, float ai, float bv, float bi) { return av > bv || (av == bv && ai < bi); }
inline auto better(fbatch av, fbatch ai, fbatch bv, fbatch bi) { return (av > bv) | ((av == bv) & (ai < bi)); }

// Pooling is a max over keys: x itself (Max) or −x with zeros mapped to −∞ (MinNonZero).
inline float key_of(PoolKind k, float x) {
  return k == PoolKind::Max ? x : (x == 0.0f ? kNegInf : -x);
}
inline fbatch key_of(PoolKind k, fbatch x) {
  return k == PoolKind::Max ? x : xsimd::select(x == fbatch(0.0f), fbatch(kNegInf), -x);
}

struct PoolWorkspace {
  std::vector<float> buf;
  // Column pass: suffix bests hv/hi (padded rows × L), running prefix gv/gi (L), band result cv/ci.
  // Row pass, one channel at a time on the transposed band: tv/ti[j][b] (padded column j, band row b),
  // suffix bests sv/si of the same shape, and one output column ov/oi.
  float *hv, *hi, *gv, *gi, *cv, *ci, *col, *tv, *ti, *sv, *si, *ov, *oi;
  PoolWorkspace(int L, int W, int r) {
    const std::size_t Lp = kBandRows + 2 * r, Wp = W + 2 * r, R = kBandRows;
    buf.resize(std::size_t(L) * (2 * Lp + 2 + 2 * R + 1) + 4 * Wp * R + 2 * R);
    float* p = buf.data();
    auto take = [&p](std::size_t n) {
      float* q = p;
      p += n;
      return q;
    };
    hv = take(Lp * L), hi = take(Lp * L), gv = take(L), gi = take(L);
    cv = take(R * L), ci = take(R * L), col = take(L);
    tv = take(Wp * R), ti = take(Wp * R), sv = take(Wp * R), si = take(Wp * R), ov = take(R), oi = take(R);
  }
};

// Column pass for output rows [r0, r1) of image xn: cv/ci[row − r0][i] = best (key, source index) over
// rows [row − r, row + r] ∩ [0, H) at element i of the row (i = u·C + c).
void column_pass(PoolKind kind, const float* xn, int H, int W, int L, int r, int r0, int r1, PoolWorkspace& ws) {
  const int s = 2 * r + 1, Lp = (r1 - r0) + 2 * r;
  // Padded row k holds source row r0 − r + k (keys −∞ and index kOutside outside the image).
  auto load = [&](int k, int i, fbatch& v, fbatch& ix) {
    const int sr = r0 - r + k;
    if (sr < 0 || sr >= H) {
      v = fbatch(kNegInf), ix = fbatch(kOutside);
      return;
    }
    v = key_of(kind, fbatch::load_unaligned(xn + int64_t(sr) * L + i));
    ix = fbatch::load_unaligned(ws.col + i) + fbatch(float(sr * W));
  };
  auto load1 = [&](int k, int i, float& v, float& ix) {
    const int sr = r0 - r + k;
    if (sr < 0 || sr >= H) {
      v = kNegInf, ix = kOutside;
      return;
    }
    v = key_of(kind, xn[int64_t(sr) * L + i]);
    ix = ws.col[i] + float(sr * W);
  };
  // Suffix bests within blocks of s padded rows.
  for (int b0 = 0; b0 < Lp; b0 += s) {
    const int e = std::min(b0 + s, Lp) - 1;
    for (int k = e; k >= b0; --k) {
      float* hv = ws.hv + int64_t(k) * L;
      float* hi = ws.hi + int64_t(k) * L;
      const float* nv = hv + L;
      const float* ni = hi + L;
      int i = 0;
      for (; i + kLanes <= L; i += kLanes) {
        fbatch v, ix;
        load(k, i, v, ix);
        if (k < e) {
          fbatch bv = fbatch::load_unaligned(nv + i), bi = fbatch::load_unaligned(ni + i);
          auto m = better(v, ix, bv, bi);
          v = xsimd::select(m, v, bv), ix = xsimd::select(m, ix, bi);
        }
        v.store_unaligned(hv + i), ix.store_unaligned(hi + i);
      }
      for (; i < L; ++i) {
        float v, ix;
        load1(k, i, v, ix);
        if (k < e && !better(v, ix, nv[i], ni[i])) v = nv[i], ix = ni[i];
        hv[i] = v, hi[i] = ix;
      }
    }
  }
  // Running prefix bests; the window of output row r0 + j is padded rows [j, j + 2r] = suffix(j) ∪ prefix(j + 2r).
  for (int k = 0; k < Lp; ++k) {
    const bool start = k % s == 0;
    const int j = k - 2 * r;
    float* ov = j >= 0 ? ws.cv + int64_t(j) * L : nullptr;
    float* oi = j >= 0 ? ws.ci + int64_t(j) * L : nullptr;
    const float* hv = j >= 0 ? ws.hv + int64_t(j) * L : nullptr;
    const float* hi = j >= 0 ? ws.hi + int64_t(j) * L : nullptr;
    int i = 0;
    for (; i + kLanes <= L; i += kLanes) {
      fbatch v, ix;
      load(k, i, v, ix);
      if (!start) {
        fbatch bv = fbatch::load_unaligned(ws.gv + i), bi = fbatch::load_unaligned(ws.gi + i);
        auto m = better(v, ix, bv, bi);
        v = xsimd::select(m, v, bv), ix = xsimd::select(m, ix, bi);
      }
      v.store_unaligned(ws.gv + i), ix.store_unaligned(ws.gi + i);
      if (ov) {
        fbatch sv = fbatch::load_unaligned(hv + i), si = fbatch::load_unaligned(hi + i);
        auto m = better(v, ix, sv, si);
        xsimd::select(m, v, sv).store_unaligned(ov + i);
        xsimd::select(m, ix, si).store_unaligned(oi + i);
      }
    }
    for (; i < L; ++i) {
      float v, ix;
      load1(k, i, v, ix);
      if (!start && !better(v, ix, ws.gv[i], ws.gi[i])) v = ws.gv[i], ix = ws.gi[i];
      ws.gv[i] = v, ws.gi[i] = ix;
      if (ov) {
        bool m = better(v, ix, hv[i], hi[i]);
        ov[i] = m ? v : hv[i];
        oi[i] = m ? ix : hi[i];
      }
    }
  }
}

// Row pass for channel c of the band (rows 0..bn−1 of cv/ci): out(b, u) = best over columns
// [u − r, u + r] ∩ [0, W) of band row b. The band is transposed so that the scans along u run on
// vectors of kBandRows band rows; emit(u, ov, oi) receives the results of column u for all band rows.
template <class Emit>
void row_pass(int bn, int W, int C, int L, int r, int c, PoolWorkspace& ws, Emit&& emit) {
  constexpr int R = kBandRows;
  const int s = 2 * r + 1, Wp = W + 2 * r;
  float *tv = ws.tv, *ti = ws.ti, *sv = ws.sv, *si = ws.si;
  for (int j = 0; j < Wp; ++j)
    if (j < r || j >= r + W || bn < R)
      for (int b = 0; b < R; ++b) tv[j * R + b] = kNegInf, ti[j * R + b] = kOutside;
  for (int b = 0; b < bn; ++b) {
    const float* rv = ws.cv + int64_t(b) * L + c;
    const float* ri = ws.ci + int64_t(b) * L + c;
    for (int u = 0; u < W; ++u) tv[(u + r) * R + b] = rv[int64_t(u) * C], ti[(u + r) * R + b] = ri[int64_t(u) * C];
  }
  auto best_of = [](float* dv, float* di, const float* av, const float* ai, const float* bv, const float* bi) {
    for (int q = 0; q < R; q += kLanes) {
      fbatch x = fbatch::load_unaligned(av + q), xi = fbatch::load_unaligned(ai + q);
      fbatch y = fbatch::load_unaligned(bv + q), yi = fbatch::load_unaligned(bi + q);
      auto m = better(x, xi, y, yi);
      xsimd::select(m, x, y).store_unaligned(dv + q);
      xsimd::select(m, xi, yi).store_unaligned(di + q);
    }
  };
  for (int b0 = 0; b0 < Wp; b0 += s) {
    const int e = std::min(b0 + s, Wp) - 1;
    std::copy(tv + e * R, tv + (e + 1) * R, sv + e * R);
    std::copy(ti + e * R, ti + (e + 1) * R, si + e * R);
    for (int j = e - 1; j >= b0; --j) best_of(sv + j * R, si + j * R, tv + j * R, ti + j * R, sv + (j + 1) * R, si + (j + 1) * R);
  }
  alignas(64) float gvb[R], gib[R];  // running prefix bests
  for (int j = 0; j < Wp; ++j) {
    if (j % s == 0) {
      std::copy(tv + j * R, tv + (j + 1) * R, gvb);
      std::copy(ti + j * R, ti + (j + 1) * R, gib);
    } else {
      best_of(gvb, gib, tv + j * R, ti + j * R, gvb, gib);
    }
    const int u = j - 2 * r;
    if (u >= 0) {
      best_of(ws.ov, ws.oi, gvb, gib, sv + u * R, si + u * R);
      emit(u, ws.ov, ws.oi);
    }
  }
}

}  // namespace

void pool2d_forward(PoolKind kind, int N, int H, int W, int C, int s, const float* x, float* y, int32_t* arg) {
  check_pool("pool2d_forward", N, H, W, C, s);
  const int r = s / 2, L = W * C;
  const int bands = (H + kBandRows - 1) / kBandRows;
  const int64_t units = int64_t(N) * bands;
#pragma omp parallel
  {
    PoolWorkspace ws(L, W, r);
    for (int i = 0; i < L; ++i) ws.col[i] = float(i / C);
#pragma omp for schedule(static)
    for (int64_t unit = 0; unit < units; ++unit) {
      const int n = int(unit / bands), r0 = int(unit % bands) * kBandRows, r1 = std::min(H, r0 + kBandRows);
      const float* xn = x + int64_t(n) * H * L;
      column_pass(kind, xn, H, W, L, r, r0, r1, ws);
      const int bn = r1 - r0;
      float* yb = y + (int64_t(n) * H + r0) * L;
      int32_t* ab = arg ? arg + (int64_t(n) * H + r0) * L : nullptr;
      for (int c = 0; c < C; ++c)
        row_pass(bn, W, C, L, r, c, ws, [&](int u, const float* ov, const float* oi) {
          const int64_t o = int64_t(u) * C + c;
          for (int b = 0; b < bn; ++b) {
            const float val = ov[b];
            if (kind == PoolKind::Max) {
              yb[b * int64_t(L) + o] = val;
              if (ab) ab[b * int64_t(L) + o] = int32_t(oi[b]);
            } else {
              const bool none = val == kNegInf;
              yb[b * int64_t(L) + o] = none ? 0.0f : -val;
              if (ab) ab[b * int64_t(L) + o] = none ? -1 : int32_t(oi[b]);
            }
          }
        });
    }
  }
}

void pool2d_backward(int N, int H, int W, int C, int s, const int32_t* arg, const float* dy, float* dx) {
  check_pool("pool2d_backward", N, H, W, C, s);
  const int r = s / 2;
  const int band = std::max(2 * r, kBandRows);  // bands of equal parity never share a source row
  const int bands = (H + band - 1) / band;
  const int64_t HW = int64_t(H) * W;
  for (int phase = 0; phase < 2; ++phase) {
    const int nb = (bands - phase + 1) / 2;  // bands phase, phase + 2, ...
    const int64_t units = int64_t(N) * nb;
#pragma omp parallel for schedule(static)
    for (int64_t unit = 0; unit < units; ++unit) {
      const int n = int(unit / nb), b = phase + 2 * int(unit % nb);
      const int r0 = b * band, r1 = std::min(H, r0 + band);
      float* dxn = dx + int64_t(n) * HW * C;
      const int32_t* an = arg + int64_t(n) * HW * C;
      const float* dyn = dy + int64_t(n) * HW * C;
      if (C == 1) {
        // Neighbouring outputs mostly share their source: sum each run of equal sources in a register
        // (run order is fixed by the shape), then add it to the source once.
        int32_t cur = -1;
        float acc = 0.0f;
        for (int64_t o = int64_t(r0) * W; o < int64_t(r1) * W; ++o) {
          const int32_t a = an[o];
          if (a == cur) {
            acc += dyn[o];
          } else {
            if (cur >= 0) dxn[cur] += acc;
            cur = a, acc = dyn[o];
          }
        }
        if (cur >= 0) dxn[cur] += acc;
      } else {
        for (int64_t p = int64_t(r0) * W; p < int64_t(r1) * W; ++p)
          for (int c = 0; c < C; ++c) {
            const int64_t o = p * C + c;
            if (an[o] >= 0) dxn[int64_t(an[o]) * C + c] += dyn[o];
          }
      }
    }
  }
}

template <class T>
void pool2d_forward_ref(PoolKind kind, int N, int H, int W, int C, int s, const T* x, T* y, int32_t* arg) {
  check_pool("pool2d_forward_ref", N, H, W, C, s);
  const int r = s / 2;
  for (int n = 0; n < N; ++n)
    for (int v = 0; v < H; ++v)
      for (int u = 0; u < W; ++u)
        for (int c = 0; c < C; ++c) {
          T best = 0;
          int32_t bi = -1;
          for (int qv = std::max(0, v - r); qv <= std::min(H - 1, v + r); ++qv)
            for (int qu = std::max(0, u - r); qu <= std::min(W - 1, u + r); ++qu) {
              T val = x[((int64_t(n) * H + qv) * W + qu) * C + c];
              bool take = kind == PoolKind::Max ? (bi < 0 || val > best) : (val != T(0) && (bi < 0 || val < best));
              if (take) best = val, bi = qv * W + qu;
            }
          const int64_t o = ((int64_t(n) * H + v) * W + u) * C + c;
          y[o] = bi < 0 ? T(0) : best;
          if (arg) arg[o] = bi;
        }
}

template <class T> void pool2d_backward_ref(int N, int H, int W, int C, const int32_t* arg, const T* dy, T* dx) {
  const int64_t HW = int64_t(H) * W;
  for (int n = 0; n < N; ++n)
    for (int64_t o = 0; o < HW * C; ++o) {
      const int64_t g = int64_t(n) * HW * C + o;
      if (arg[g] >= 0) dx[(int64_t(n) * HW + arg[g]) * C + o % C] += dy[g];
    }
}

template void pool2d_forward_ref<float>(PoolKind, int, int, int, int, int, const float*, float*, int32_t*);
template void pool2d_forward_ref<double>(PoolKind, int, int, int, int, int, const double*, double*, int32_t*);
template void pool2d_backward_ref<float>(int, int, int, int, const int32_t*, const float*, float*);
template void pool2d_backward_ref<double>(int, int, int, int, const int32_t*, const double*, double*);

}  // namespace mondi::kernels
