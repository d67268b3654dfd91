#include "kernels/grid_sample.h"

#include <algorithm>
#include <initializer_list>
#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

#include <xsimd/xsimd.hpp>

namespace mondi::kernels {

void check_sample_geom(const SampleGeom& g, const char* what) {
  if (g.N <= 0 || g.H <= 0 || g.W <= 0 || g.C <= 0 || g.Ho <= 0 || g.Wo <= 0)
    throw std::invalid_argument(std::string(what) + ": grid_sample sizes must be positive (N=" +
                                std::to_string(g.N) + " H=" + std::to_string(g.H) + " W=" + std::to_string(g.W) +
                                " C=" + std::to_string(g.C) + " Ho=" + std::to_string(g.Ho) +
                                " Wo=" + std::to_string(g.Wo) + ")");
}

namespace {

// Padding of one coordinate; `mult` is d(padded)/d(raw). Zeros keeps the coordinate but bounds it to
// [−2, size+1] (every corner is outside beyond that), so ⌊·⌋ always fits an int.
template <class T> inline T pad_coord(T c, int size, Padding p, T& mult) {
  if (p == Padding::Border) {
    const T hi = T(size - 1);
    if (c > T(0) && c < hi) {
      mult = T(1);
      return c;
    }
    mult = T(0);
    return c >= hi ? hi : T(0);
  }
  mult = T(1);
  if (!(c >= T(-2))) return T(-2);
  if (c > T(size + 1)) return T(size + 1);
  return c;
}

// Bilinear footprint of one sample: corners nw, ne, sw, se.
template <class T> struct Tap {
  int64_t off[4];  // element offsets in the sample's image, clamped into it (read/written with weight 0)
  T wt[4];         // bilinear weights, 0 for corners outside
  T in[4];         // 1 for corners inside, else 0
  T e, w, n, s;
  T mx, my;
  int x0, y0;
};

template <class T> inline Tap<T> make_tap(const T* xy, int H, int W, int C, Padding p) {
  Tap<T> t;
  const T x = pad_coord(xy[0], W, p, t.mx), y = pad_coord(xy[1], H, p, t.my);
  const T fx = std::floor(x), fy = std::floor(y);
  t.x0 = int(fx), t.y0 = int(fy);
  t.w = x - fx, t.e = T(1) - t.w, t.n = y - fy, t.s = T(1) - t.n;
  const int x1 = t.x0 + 1, y1 = t.y0 + 1;
  const bool ix0 = t.x0 >= 0 && t.x0 < W, ix1 = x1 >= 0 && x1 < W;
  const bool iy0 = t.y0 >= 0 && t.y0 < H, iy1 = y1 >= 0 && y1 < H;
  const int64_t cx0 = std::clamp(t.x0, 0, W - 1), cx1 = std::clamp(x1, 0, W - 1);
  const int64_t cy0 = std::clamp(t.y0, 0, H - 1), cy1 = std::clamp(y1, 0, H - 1);
  t.off[0] = (cy0 * W + cx0) * C, t.off[1] = (cy0 * W + cx1) * C;
  t.off[2] = (cy1 * W + cx0) * C, t.off[3] = (cy1 * W + cx1) * C;
  t.in[0] = T(ix0 && iy0), t.in[1] = T(ix1 && iy0), t.in[2] = T(ix0 && iy1), t.in[3] = T(ix1 && iy1);
  t.wt[0] = (t.s * t.e) * t.in[0], t.wt[1] = (t.s * t.w) * t.in[1];
  t.wt[2] = (t.n * t.e) * t.in[2], t.wt[3] = (t.n * t.w) * t.in[3];
  return t;
}

template <class T> inline T inside(const T* xy, int H, int W) {
  return T(xy[0] >= T(0) && xy[0] <= T(W - 1) && xy[1] >= T(0) && xy[1] <= T(H - 1));
}

// Σ_c dout[c]·(...) for the coordinate gradient of one sample (corners outside read 0).
template <class T, int CT>
inline void coord_grad(const Tap<T>& t, const T* img, const T* go, int C, T* dxy) {
  const int CC = CT > 0 ? CT : C;
  T gx = 0, gy = 0;
  for (int c = 0; c < CC; ++c) {
    const T nw = img[t.off[0] + c] * t.in[0], ne = img[t.off[1] + c] * t.in[1];
    const T sw = img[t.off[2] + c] * t.in[2], se = img[t.off[3] + c] * t.in[3];
    gx = gx + ((ne - nw) * t.s + (se - sw) * t.n) * go[c];
    gy = gy + ((sw - nw) * t.e + (se - ne) * t.w) * go[c];
  }
  dxy[0] += gx * t.mx;
  dxy[1] += gy * t.my;
}

template <class T, int CT> inline void interpolate(const Tap<T>& t, const T* img, int C, T* o) {
  const int CC = CT > 0 ? CT : C;
  const T* a = img + t.off[0];
  const T* b = img + t.off[1];
  const T* c_ = img + t.off[2];
  const T* d = img + t.off[3];
  for (int c = 0; c < CC; ++c) o[c] = a[c] * t.wt[0] + b[c] * t.wt[1] + c_[c] * t.wt[2] + d[c] * t.wt[3];
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// Reference: one sample after the other.

template <class T> void grid_sample_ref(const SampleGeom& g, const T* image, const T* coords, T* out, T* valid) {
  check_sample_geom(g, "grid_sample_ref");
  const int64_t P = int64_t(g.Ho) * g.Wo;
  for (int n = 0; n < g.N; ++n) {
    const T* img = image + int64_t(n) * g.H * g.W * g.C;
    for (int64_t q = 0; q < P; ++q) {
      const int64_t t = n * P + q;
      const Tap<T> tap = make_tap(coords + 2 * t, g.H, g.W, g.C, g.padding);
      for (int c = 0; c < g.C; ++c) {
        T acc = 0;
        for (int k = 0; k < 4; ++k)
          if (tap.in[k] != T(0)) acc = acc + img[tap.off[k] + c] * tap.wt[k];
        out[t * g.C + c] = acc;
      }
      if (valid) valid[t] = inside(coords + 2 * t, g.H, g.W);
    }
  }
}

template <class T>
void grid_sample_backward_ref(const SampleGeom& g, const T* image, const T* coords, const T* dout, T* dimage,
                              T* dcoords) {
  check_sample_geom(g, "grid_sample_backward_ref");
  const int64_t P = int64_t(g.Ho) * g.Wo, S = int64_t(g.H) * g.W * g.C;
  for (int n = 0; n < g.N; ++n)
    for (int64_t q = 0; q < P; ++q) {
      const int64_t t = n * P + q;
      const Tap<T> tap = make_tap(coords + 2 * t, g.H, g.W, g.C, g.padding);
      const T* go = dout + t * g.C;
      if (dimage)
        for (int k = 0; k < 4; ++k)
          if (tap.in[k] != T(0))
            for (int c = 0; c < g.C; ++c) dimage[n * S + tap.off[k] + c] += tap.wt[k] * go[c];
      if (dcoords) coord_grad<T, 0>(tap, image + n * S, go, g.C, dcoords + 2 * t);
    }
}

// ---------------------------------------------------------------------------------------------
// Fast kernels. Forward and the coordinate gradient are gathers: one (sample, output row) per work
// item, disjoint writes. The bilinear footprints of L = batch size consecutive samples are computed
// with xsimd in the same operation order as the scalar reference (so forward and coordinate gradient
// are bitwise equal to it); corner values are fetched with vector gathers per channel for C ≤ 4
// (masked 128-bit loads per sample for C = 3 in the forward pass), and each sample's channel loop
// runs over contiguous memory for wider images.
//
// The image gradient is a scatter: sample t adds to the 2×2 pixels at rows y₀ and y₀+1. It is made
// deterministic without atomics or racing writes by giving every work item a band of SOURCE rows of
// one image that only it writes, and fixing the order in which a band visits the samples:
//  * span method (usual warps): each output row's y₀ range is computed first; a band [r0, r1) of
//    kSpanBandRows rows scans, in increasing order, the output rows whose range meets [r0−1, r1−1],
//    in chunks of L samples, and adds each corner that falls into its rows, corner by corner (nw, ne,
//    sw, se) within a chunk. Output rows are re-read by at most a few bands.
//  * bucketed method (when the spans are so wide that bands would re-read the coordinates more than
//    kSpanMaxRescan times): the samples of each image are bucketed by y₀ with a stable counting sort;
//    a band of kBandRows rows walks the buckets y₀ = r0−1 … r1−1 in order, in chunks of L listed
//    samples, adding corners as above.
// Either way the order in which any pixel receives its contributions depends only on the coordinates
// and the shape — never on the thread count or the schedule.

namespace {

using bf = xsimd::batch<float>;
using bi = xsimd::batch<int32_t>;
constexpr int L = int(bf::size);
static_assert(int(bi::size) == L, "float and int32 batches must have the same width");

constexpr int kGatherChannels = 4;  // up to this many channels use per-channel vector gathers

// xsimd 8.1 gathers floats element by element; use the hardware gather where there is one.
inline bf gather(const float* base, const bi& idx) {
#if defined(__AVX512F__)
  if constexpr (L == 16) return _mm512_i32gather_ps(idx, base, 4);
#elif defined(__AVX2__)
  if constexpr (L == 8) return _mm256_i32gather_ps(base, idx, 4);
#endif
  return bf::gather(base, idx);
}

bi iota() {
  alignas(64) int32_t v[L];
  for (int i = 0; i < L; ++i) v[i] = i;
  return bi::load_aligned(v);
}

inline bf pad_v(bf c, int size, Padding p, bf& mult) {
  const bf zero(0.f), one(1.f);
  if (p == Padding::Border) {
    const bf hi(float(size - 1));
    mult = xsimd::select((c > zero) & (c < hi), one, zero);
    return xsimd::min(xsimd::select(c > zero, c, zero), hi);
  }
  mult = one;
  return xsimd::min(xsimd::select(c >= bf(-2.f), c, bf(-2.f)), bf(float(size + 1)));
}

struct VTap {
  bi off[4];
  bf wt[4], in[4];
  bf e, w, n, s, mx, my, fy;
};

inline VTap make_vtap(bf xs, bf ys, const SampleGeom& g) {
  VTap t;
  const bf zero(0.f), one(1.f);
  const bf x = pad_v(xs, g.W, g.padding, t.mx), y = pad_v(ys, g.H, g.padding, t.my);
  const bf fx = xsimd::floor(x);
  t.fy = xsimd::floor(y);
  t.w = x - fx, t.e = one - t.w, t.n = y - t.fy, t.s = one - t.n;
  const bf Wm1(float(g.W - 1)), Hm1(float(g.H - 1));
  const auto ix0 = (fx >= zero) & (fx <= Wm1), ix1 = (fx >= bf(-1.f)) & (fx <= bf(float(g.W - 2)));
  const auto iy0 = (t.fy >= zero) & (t.fy <= Hm1), iy1 = (t.fy >= bf(-1.f)) & (t.fy <= bf(float(g.H - 2)));
  t.in[0] = xsimd::select(ix0 & iy0, one, zero), t.in[1] = xsimd::select(ix1 & iy0, one, zero);
  t.in[2] = xsimd::select(ix0 & iy1, one, zero), t.in[3] = xsimd::select(ix1 & iy1, one, zero);
  t.wt[0] = (t.s * t.e) * t.in[0], t.wt[1] = (t.s * t.w) * t.in[1];
  t.wt[2] = (t.n * t.e) * t.in[2], t.wt[3] = (t.n * t.w) * t.in[3];
  const bi cx0 = xsimd::to_int(xsimd::min(xsimd::max(fx, zero), Wm1));
  const bi cx1 = xsimd::to_int(xsimd::min(xsimd::max(fx + one, zero), Wm1));
  const bi cy0 = xsimd::to_int(xsimd::min(xsimd::max(t.fy, zero), Hm1));
  const bi cy1 = xsimd::to_int(xsimd::min(xsimd::max(t.fy + one, zero), Hm1));
  const bi Wv(g.W), Cv(g.C);
  t.off[0] = (cy0 * Wv + cx0) * Cv, t.off[1] = (cy0 * Wv + cx1) * Cv;
  t.off[2] = (cy1 * Wv + cx0) * Cv, t.off[3] = (cy1 * Wv + cx1) * Cv;
  return t;
}

#if defined(__AVX512F__)
constexpr bool kAvx512 = L == 16;
inline __m512i index16(std::initializer_list<int> v) {
  alignas(64) int32_t a[16];
  int i = 0;
  for (int x : v) a[i++] = x;
  return _mm512_load_si512(a);
}
#else
constexpr bool kAvx512 = false;
#endif

// (x, y) pairs of L consecutive samples → xs, ys.
inline void load_xy(const float* xy, const bi& idx2, bf& xs, bf& ys) {
#if defined(__AVX512F__)
  if constexpr (kAvx512) {
    static const __m512i even = index16({0, 2, 4, 6, 8, 10, 12, 14, 16, 18, 20, 22, 24, 26, 28, 30});
    static const __m512i odd = index16({1, 3, 5, 7, 9, 11, 13, 15, 17, 19, 21, 23, 25, 27, 29, 31});
    const __m512 a = _mm512_loadu_ps(xy), b = _mm512_loadu_ps(xy + 16);
    xs = _mm512_permutex2var_ps(a, even, b);
    ys = _mm512_permutex2var_ps(a, odd, b);
    return;
  }
#endif
  xs = gather(xy, idx2);
  ys = gather(xy + 1, idx2);
}

// A sample can touch the image when its top-left corner (x₀, y₀) lies in [−1, W−1] × [−1, H−1].
inline bool in_reach(const Tap<float>& t, const SampleGeom& g) {
  return t.x0 >= -1 && t.x0 <= g.W - 1 && t.y0 >= -1 && t.y0 <= g.H - 1;
}

// The same for L consecutive samples at c (interleaved x, y): returns floor(y), sets `ok` per lane.
inline bf floor_y_in_reach(const SampleGeom& g, const float* c, const bi& idx2, xsimd::batch_bool<float>& ok) {
  bf xs, ys, m;
  load_xy(c, idx2, xs, ys);
  const bf fx = xsimd::floor(pad_v(xs, g.W, g.padding, m)), fy = xsimd::floor(pad_v(ys, g.H, g.padding, m));
  ok = (fx >= bf(-1.f)) & (fx <= bf(float(g.W - 1))) & (fy >= bf(-1.f)) & (fy <= bf(float(g.H - 1)));
  return fy;
}

// o[j·C + c] = v[c][j] for the L samples of a chunk (C ≤ kGatherChannels).
inline void store_channels(const bf* v, int C, float* o) {
  if (C == 1) {
    v[0].store_unaligned(o);
    return;
  }
#if defined(__AVX512F__)
  if (kAvx512 && C == 3) {
    // Output float p = 3j + c comes from v[c][j]: two-source permutes of v[0], v[1], then v[2] blended in.
    static const __m512i i01[3] = {
        index16({0, 16, 0, 1, 17, 0, 2, 18, 0, 3, 19, 0, 4, 20, 0, 5}),
        index16({21, 0, 6, 22, 0, 7, 23, 0, 8, 24, 0, 9, 25, 0, 10, 26}),
        index16({0, 11, 27, 0, 12, 28, 0, 13, 29, 0, 14, 30, 0, 15, 31, 0})};
    static const __m512i i2[3] = {index16({0, 0, 0, 0, 0, 1, 0, 0, 2, 0, 0, 3, 0, 0, 4, 0}),
                                  index16({0, 5, 0, 0, 6, 0, 0, 7, 0, 0, 8, 0, 0, 9, 0, 0}),
                                  index16({10, 0, 0, 11, 0, 0, 12, 0, 0, 13, 0, 0, 14, 0, 0, 15})};
    static const __mmask16 m2[3] = {0x4924, 0x2492, 0x9249};
    for (int k = 0; k < 3; ++k) {
      const __m512 ab = _mm512_permutex2var_ps(v[0], i01[k], v[1]);
      _mm512_storeu_ps(o + 16 * k, _mm512_mask_permutexvar_ps(ab, m2[k], i2[k], v[2]));
    }
    return;
  }
#endif
  alignas(64) float tmp[kGatherChannels][L];
  for (int c = 0; c < C; ++c) v[c].store_aligned(tmp[c]);
  for (int j = 0; j < L; ++j)
    for (int c = 0; c < C; ++c) o[j * C + c] = tmp[c][j];
}

// c[k][j] = p[3j + k] for the L samples of a chunk (three channels, AVX-512 only).
#if defined(__AVX512F__)
inline void load_channels3(const float* p, bf* c) {
  struct Tables {
    __m512i i01[3], i2[3];
    __mmask16 m[3];
    Tables() {
      for (int k = 0; k < 3; ++k) {
        alignas(64) int32_t a[16], b[16];
        m[k] = 0;
        for (int j = 0; j < 16; ++j) {
          const int q = 3 * j + k;
          a[j] = q < 32 ? q : 0, b[j] = q >= 32 ? q - 32 : 0;
          if (q >= 32) m[k] = __mmask16(m[k] | (1u << j));
        }
        i01[k] = _mm512_load_si512(a), i2[k] = _mm512_load_si512(b);
      }
    }
  };
  static const Tables t;
  const __m512 d0 = _mm512_loadu_ps(p), d1 = _mm512_loadu_ps(p + 16), d2 = _mm512_loadu_ps(p + 32);
  for (int k = 0; k < 3; ++k)
    c[k] = _mm512_mask_permutexvar_ps(_mm512_permutex2var_ps(d0, t.i01[k], d1), t.m[k], t.i2[k], d2);
}
#endif

// d[2j] += x[j], d[2j+1] += y[j].
inline void add_pairs(const bf& x, const bf& y, float* d) {
#if defined(__AVX512F__)
  if constexpr (kAvx512) {
    static const __m512i lo = index16({0, 16, 1, 17, 2, 18, 3, 19, 4, 20, 5, 21, 6, 22, 7, 23});
    static const __m512i hi = index16({8, 24, 9, 25, 10, 26, 11, 27, 12, 28, 13, 29, 14, 30, 15, 31});
    _mm512_storeu_ps(d, _mm512_add_ps(_mm512_loadu_ps(d), _mm512_permutex2var_ps(x, lo, y)));
    _mm512_storeu_ps(d + 16, _mm512_add_ps(_mm512_loadu_ps(d + 16), _mm512_permutex2var_ps(x, hi, y)));
    return;
  }
#endif
  alignas(64) float tx[L], ty[L];
  x.store_aligned(tx);
  y.store_aligned(ty);
  for (int j = 0; j < L; ++j) d[2 * j] += tx[j], d[2 * j + 1] += ty[j];
}

void forward_rows(const SampleGeom& g, const float* image, const float* coords, float* out, float* valid) {
  const int64_t rows = int64_t(g.N) * g.Ho, S = int64_t(g.H) * g.W * g.C;
  const int C = g.C;
  const bi idx2 = iota() * bi(2);
#pragma omp parallel for schedule(static)
  for (int64_t r = 0; r < rows; ++r) {
    const float* img = image + (r / g.Ho) * S;
    const int64_t t0 = r * g.Wo;
    int i = 0;
    for (; i + L <= g.Wo; i += L) {
      const int64_t t = t0 + i;
      bf xs, ys;
      load_xy(coords + 2 * t, idx2, xs, ys);
      const VTap v = make_vtap(xs, ys, g);
      float* o = out + t * C;
#if defined(__AVX512VL__)
      if (kAvx512 && C == 3) {
        // Three channels: one masked 128-bit load per corner (no over-read), lane-wise the same arithmetic.
        alignas(64) int32_t off[4][L];
        alignas(64) float wt[4][L];
        for (int k = 0; k < 4; ++k) v.off[k].store_aligned(off[k]), v.wt[k].store_aligned(wt[k]);
        for (int j = 0; j < L; ++j) {
          const __m128 a = _mm_mul_ps(_mm_maskz_loadu_ps(7, img + off[0][j]), _mm_set1_ps(wt[0][j]));
          const __m128 b = _mm_mul_ps(_mm_maskz_loadu_ps(7, img + off[1][j]), _mm_set1_ps(wt[1][j]));
          const __m128 c = _mm_mul_ps(_mm_maskz_loadu_ps(7, img + off[2][j]), _mm_set1_ps(wt[2][j]));
          const __m128 d = _mm_mul_ps(_mm_maskz_loadu_ps(7, img + off[3][j]), _mm_set1_ps(wt[3][j]));
          _mm_mask_storeu_ps(o + 3 * j, 7, _mm_add_ps(_mm_add_ps(_mm_add_ps(a, b), c), d));
        }
      } else
#endif
      if (C <= kGatherChannels) {
        bf acc[kGatherChannels];
        for (int c = 0; c < C; ++c) {
          const float* ic = img + c;
          acc[c] = gather(ic, v.off[0]) * v.wt[0] + gather(ic, v.off[1]) * v.wt[1] + gather(ic, v.off[2]) * v.wt[2] +
                   gather(ic, v.off[3]) * v.wt[3];
        }
        store_channels(acc, C, o);
      } else {
        alignas(64) int32_t off[4][L];
        alignas(64) float wt[4][L];
        for (int k = 0; k < 4; ++k) v.off[k].store_aligned(off[k]), v.wt[k].store_aligned(wt[k]);
        for (int j = 0; j < L; ++j) {
          const float *a = img + off[0][j], *b = img + off[1][j], *c_ = img + off[2][j], *d = img + off[3][j];
          float* oj = o + j * C;
          for (int c = 0; c < C; ++c) oj[c] = a[c] * wt[0][j] + b[c] * wt[1][j] + c_[c] * wt[2][j] + d[c] * wt[3][j];
        }
      }
      if (valid) {
        const bf zero(0.f);
        const auto in = (xs >= zero) & (xs <= bf(float(g.W - 1))) & (ys >= zero) & (ys <= bf(float(g.H - 1)));
        xsimd::select(in, bf(1.f), zero).store_unaligned(valid + t);
      }
    }
    for (; i < g.Wo; ++i) {
      const int64_t t = t0 + i;
      const Tap<float> tap = make_tap(coords + 2 * t, g.H, g.W, C, g.padding);
      interpolate<float, 0>(tap, img, C, out + t * C);
      if (valid) valid[t] = inside(coords + 2 * t, g.H, g.W);
    }
  }
}

void coord_grad_rows(const SampleGeom& g, const float* image, const float* coords, const float* dout, float* dcoords) {
  const int64_t rows = int64_t(g.N) * g.Ho, S = int64_t(g.H) * g.W * g.C;
  const int C = g.C;
  const bi idx2 = iota() * bi(2), idxC = iota() * bi(C);
#pragma omp parallel for schedule(static)
  for (int64_t r = 0; r < rows; ++r) {
    const float* img = image + (r / g.Ho) * S;
    const int64_t t0 = r * g.Wo;
    int i = 0;
    if (C <= kGatherChannels)
      for (; i + L <= g.Wo; i += L) {
        const int64_t t = t0 + i;
        bf xs, ys;
        load_xy(coords + 2 * t, idx2, xs, ys);
        const VTap v = make_vtap(xs, ys, g);
        bf gx(0.f), gy(0.f), gos[kGatherChannels];
#if defined(__AVX512F__)
        if (kAvx512 && C == 3) load_channels3(dout + t * C, gos);
        else
#endif
          for (int c = 0; c < C; ++c) gos[c] = gather(dout + t * C + c, idxC);
        for (int c = 0; c < C; ++c) {
          const float* ic = img + c;
          const bf nw = gather(ic, v.off[0]) * v.in[0], ne = gather(ic, v.off[1]) * v.in[1];
          const bf sw = gather(ic, v.off[2]) * v.in[2], se = gather(ic, v.off[3]) * v.in[3];
          const bf go = gos[c];
          gx = gx + ((ne - nw) * v.s + (se - sw) * v.n) * go;
          gy = gy + ((sw - nw) * v.e + (se - ne) * v.w) * go;
        }
        add_pairs(gx * v.mx, gy * v.my, dcoords + 2 * t);
      }
    for (; i < g.Wo; ++i) {
      const int64_t t = t0 + i;
      const Tap<float> tap = make_tap(coords + 2 * t, g.H, g.W, C, g.padding);
      coord_grad<float, 0>(tap, img, dout + t * C, C, dcoords + 2 * t);
    }
  }
}

constexpr int kBandRows = 8;

template <int CT> inline void add_corner(float* dst, float wt, const float* go, int C) {
  const int CC = CT > 0 ? CT : C;
  for (int c = 0; c < CC; ++c) dst[c] += wt * go[c];
}

// The image-gradient scatter of one chunk of m ≤ L samples with footprints v into the source rows
// [r0, r1) that the calling work item owns: corner k of sample j adds wt·dout_j to its pixel when the
// corner's row lies in the band. Corner-major within the chunk (nw, ne, sw, se, each over the samples in
// order): neighbouring samples share corners (one's ne is the next one's nw), so sample-major order would
// chain every update on the previous store. dout(j) points at sample j's output gradient.
template <int CT, class Dout>
inline void scatter_into_band(const VTap& v, int m, int r0, int r1, float* dimg, Dout dout, int C) {
  alignas(64) int32_t off[4][L], y0[L];
  alignas(64) float wt[4][L];
  for (int k = 0; k < 4; ++k) v.off[k].store_aligned(off[k]), v.wt[k].store_aligned(wt[k]);
  xsimd::to_int(v.fy).store_aligned(y0);
  for (int k = 0; k < 4; ++k) {
    const int dy = k < 2 ? 0 : 1;
    for (int j = 0; j < m; ++j)
      if (y0[j] + dy >= r0 && y0[j] + dy < r1) add_corner<CT>(dimg + off[k][j], wt[k][j], dout(j), C);
  }
}

template <int CT>
void image_grad_bucketed(const SampleGeom& g, const float* coords, const float* dout, float* dimage) {
  const int64_t P = int64_t(g.Ho) * g.Wo, S = int64_t(g.H) * g.W * g.C;
  const int B = g.H + 1;  // buckets per image: y₀ + 1 ∈ [0, H]
  static thread_local std::vector<int32_t> order, keys;
  static thread_local std::vector<int64_t> start;
  order.resize(size_t(g.N) * P);
  keys.resize(size_t(g.N) * P);
  start.resize(size_t(g.N) * (B + 1));
  int32_t* ord = order.data();
  int32_t* key = keys.data();
  int64_t* st = start.data();
  const bi idx2 = iota() * bi(2);

  // Bucket key of every sample (−1 when no corner can be inside), then a stable counting sort.
  const int64_t rows = int64_t(g.N) * g.Ho;
#pragma omp parallel for schedule(static)
  for (int64_t r = 0; r < rows; ++r) {
    const int64_t t0 = r * g.Wo;
    int i = 0;
    for (; i + L <= g.Wo; i += L) {
      xsimd::batch_bool<float> ok;
      const bf fy = floor_y_in_reach(g, coords + 2 * (t0 + i), idx2, ok);
      xsimd::to_int(xsimd::select(ok, fy + bf(1.f), bf(-1.f))).store_unaligned(key + t0 + i);
    }
    for (; i < g.Wo; ++i) {
      const Tap<float> tap = make_tap(coords + 2 * (t0 + i), g.H, g.W, g.C, g.padding);
      key[t0 + i] = in_reach(tap, g) ? tap.y0 + 1 : -1;
    }
  }
#pragma omp parallel for schedule(static)
  for (int n = 0; n < g.N; ++n) {
    const int32_t* kn = key + n * P;
    int64_t* s = st + int64_t(n) * (B + 1);
    // Warps keep long runs of equal keys, so counts and insert positions are carried in registers
    // along a run instead of incrementing one memory counter per sample.
    std::fill(s, s + B + 1, 0);
    for (int64_t q = 0; q < P;) {
      const int32_t k = kn[q];
      int64_t e = q + 1;
      while (e < P && kn[e] == k) ++e;
      if (k >= 0) s[k + 1] += e - q;
      q = e;
    }
    for (int b = 0; b < B; ++b) s[b + 1] += s[b];
    std::vector<int64_t> pos(s, s + B);
    int32_t* o = ord + n * P;
    for (int64_t q = 0; q < P;) {
      const int32_t k = kn[q];
      int64_t e = q + 1;
      while (e < P && kn[e] == k) ++e;
      if (k >= 0) {
        int32_t* dst = o + pos[k];
        for (int64_t j = q; j < e; ++j) dst[j - q] = int32_t(j);
        pos[k] += e - q;
      }
      q = e;
    }
  }

  const int bands = (g.H + kBandRows - 1) / kBandRows;
  const int64_t items = int64_t(g.N) * bands;
#pragma omp parallel for schedule(dynamic, 1)
  for (int64_t it = 0; it < items; ++it) {
    const int n = int(it / bands), r0 = int(it % bands) * kBandRows, r1 = std::min(g.H, r0 + kBandRows);
    const float* xy = coords + 2 * n * P;
    const float* go = dout + n * P * g.C;
    const int32_t* o = ord + n * P;
    const int64_t* s = st + int64_t(n) * (B + 1);
    float* dimg = dimage + n * S;
    const int64_t lo = s[r0], hi = s[r1 + 1];  // buckets y₀ = r0−1 … r1−1
    for (int64_t i = lo; i < hi; i += L) {
      const int m = int(std::min<int64_t>(L, hi - i));
      alignas(64) int32_t qs[L];
      bi q;
      if (m == L) {
        q = bi::load_unaligned(o + i);
        q.store_aligned(qs);
      } else {
        for (int j = 0; j < L; ++j) qs[j] = o[i + (j < m ? j : 0)];
        q = bi::load_aligned(qs);
      }
      const bi q2 = q * bi(2);
      const VTap v = make_vtap(gather(xy, q2), gather(xy + 1, q2), g);
      scatter_into_band<CT>(v, m, r0, r1, dimg, [&](int j) { return go + int64_t(qs[j]) * g.C; }, g.C);
    }
  }
}

// y₀ range [lo, hi] of the samples of each output row that can touch the image (lo > hi: none).
void row_spans(const SampleGeom& g, const float* coords, int32_t* lo, int32_t* hi) {
  const int64_t rows = int64_t(g.N) * g.Ho;
  const bi idx2 = iota() * bi(2);
#pragma omp parallel for schedule(static)
  for (int64_t r = 0; r < rows; ++r) {
    const int64_t t0 = r * g.Wo;
    const bf big(float(1 << 30));
    bf mn = big, mx = -big;
    int i = 0;
    for (; i + L <= g.Wo; i += L) {
      xsimd::batch_bool<float> ok;
      const bf fy = floor_y_in_reach(g, coords + 2 * (t0 + i), idx2, ok);
      mn = xsimd::min(mn, xsimd::select(ok, fy, big));
      mx = xsimd::max(mx, xsimd::select(ok, fy, -big));
    }
    alignas(64) float vmn[L], vmx[L];
    mn.store_aligned(vmn);
    mx.store_aligned(vmx);
    int32_t a = 1 << 30, b = -(1 << 30);
    for (int j = 0; j < L; ++j) a = std::min(a, int32_t(vmn[j])), b = std::max(b, int32_t(vmx[j]));
    for (; i < g.Wo; ++i) {
      const Tap<float> tap = make_tap(coords + 2 * (t0 + i), g.H, g.W, g.C, g.padding);
      if (in_reach(tap, g)) a = std::min(a, tap.y0), b = std::max(b, tap.y0);
    }
    lo[r] = a, hi[r] = b;
  }
}

constexpr int kSpanBandRows = 32;
constexpr int kSpanMaxRescan = 3;  // span method while Σ_bands (rows scanned) ≤ this × rows

// Span method: a band of source rows [r0, r1) scans, in order, the output rows whose y₀ span meets
// [r0−1, r1−1] and adds the corners that fall into its rows (chunk by chunk, corner by corner).
template <int CT>
void image_grad_spans(const SampleGeom& g, const float* coords, const float* dout, float* dimage, const int32_t* lo,
                      const int32_t* hi) {
  const int64_t P = int64_t(g.Ho) * g.Wo, S = int64_t(g.H) * g.W * g.C;
  const int bands = (g.H + kSpanBandRows - 1) / kSpanBandRows;
  const int64_t items = int64_t(g.N) * bands;
  const bi idx2 = iota() * bi(2);
#pragma omp parallel for schedule(dynamic, 1)
  for (int64_t it = 0; it < items; ++it) {
    const int n = int(it / bands), r0 = int(it % bands) * kSpanBandRows, r1 = std::min(g.H, r0 + kSpanBandRows);
    const float* go = dout + n * P * g.C;
    float* dimg = dimage + n * S;
    for (int tr = 0; tr < g.Ho; ++tr) {
      const int64_t row = int64_t(n) * g.Ho + tr;
      if (lo[row] > r1 - 1 || hi[row] < r0 - 1) continue;
      const int64_t t0 = row * g.Wo;
      int i = 0;
      for (; i + L <= g.Wo; i += L) {
        bf xs, ys;
        load_xy(coords + 2 * (t0 + i), idx2, xs, ys);
        const VTap v = make_vtap(xs, ys, g);
        const float* gq = go + (int64_t(tr) * g.Wo + i) * g.C;
        scatter_into_band<CT>(v, L, r0, r1, dimg, [&](int j) { return gq + j * g.C; }, g.C);
      }
      for (; i < g.Wo; ++i) {
        const Tap<float> tap = make_tap(coords + 2 * (t0 + i), g.H, g.W, g.C, g.padding);
        const float* gq = go + (int64_t(tr) * g.Wo + i) * g.C;
        for (int k = 0; k < 4; ++k) {
          const int y = tap.y0 + (k < 2 ? 0 : 1);
          if (y >= r0 && y < r1) add_corner<CT>(dimg + tap.off[k], tap.wt[k], gq, g.C);
        }
      }
    }
  }
}

template <int CT>
void image_grad(const SampleGeom& g, const float* coords, const float* dout, float* dimage) {
  const int64_t rows = int64_t(g.N) * g.Ho;
  std::vector<int32_t> lo(rows), hi(rows);
  row_spans(g, coords, lo.data(), hi.data());
  const int bands = (g.H + kSpanBandRows - 1) / kSpanBandRows;
  int64_t scanned = 0;
  for (int64_t r = 0; r < rows; ++r)
    for (int b = 0; b < bands; ++b) {
      const int r0 = b * kSpanBandRows, r1 = std::min(g.H, r0 + kSpanBandRows);
      scanned += !(lo[r] > r1 - 1 || hi[r] < r0 - 1);
    }
  if (scanned <= kSpanMaxRescan * rows) image_grad_spans<CT>(g, coords, dout, dimage, lo.data(), hi.data());
  else image_grad_bucketed<CT>(g, coords, dout, dimage);
}

void check_int32_offsets(const SampleGeom& g, const char* what) {
  if (int64_t(g.H) * g.W * g.C >= (int64_t(1) << 31) || int64_t(g.Ho) * g.Wo * 2 >= (int64_t(1) << 31))
    throw std::invalid_argument(std::string(what) + ": one image must hold fewer than 2^31 elements");
}

}  // namespace

void grid_sample(const SampleGeom& g, const float* image, const float* coords, float* out, float* valid) {
  check_sample_geom(g, "grid_sample");
  check_int32_offsets(g, "grid_sample");
  forward_rows(g, image, coords, out, valid);
}

void grid_sample_backward(const SampleGeom& g, const float* image, const float* coords, const float* dout,
                          float* dimage, float* dcoords) {
  check_sample_geom(g, "grid_sample_backward");
  check_int32_offsets(g, "grid_sample_backward");
  if (dimage) {
    if (g.C == 1) image_grad<1>(g, coords, dout, dimage);
    else if (g.C == 3) image_grad<3>(g, coords, dout, dimage);
    else image_grad<0>(g, coords, dout, dimage);
  }
  if (dcoords) coord_grad_rows(g, image, coords, dout, dcoords);
}

#define MONDI_INSTANTIATE(T)                                                                          \
  template void grid_sample_ref<T>(const SampleGeom&, const T*, const T*, T*, T*);                   \
  template void grid_sample_backward_ref<T>(const SampleGeom&, const T*, const T*, const T*, T*, T*);
MONDI_INSTANTIATE(float)
MONDI_INSTANTIATE(double)
#undef MONDI_INSTANTIATE

}  // namespace mondi::kernels
