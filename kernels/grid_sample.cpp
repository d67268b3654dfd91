#include "kernels/grid_sample.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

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
// item, disjoint writes.
//
// The image gradient is a scatter: sample t adds to the 2×2 pixels at rows y₀ and y₀+1. To make it
// deterministic without atomics, the samples of each image are first bucketed by y₀ with a stable
// counting sort (bucket y₀ lists its samples in increasing index order). Work items are then bands
// of source rows [r0, r1) of one image; a band walks the buckets y₀ = r0−1 … r1−1 in order and, for
// each listed sample, adds its north corners to row y₀ if that row is in the band and its south
// corners to row y₀+1 if that row is in the band. Every pixel of row r thus receives, in this fixed
// order, the south contributions of bucket r−1 and then the north contributions of bucket r, each in
// sample order — whatever the band height, the thread count or the schedule. Each band owns its rows,
// so no two threads ever write the same element.

namespace {

template <int CT> void forward_rows(const SampleGeom& g, const float* image, const float* coords, float* out, float* valid) {
  const int64_t rows = int64_t(g.N) * g.Ho, S = int64_t(g.H) * g.W * g.C;
#pragma omp parallel for schedule(static)
  for (int64_t r = 0; r < rows; ++r) {
    const float* img = image + (r / g.Ho) * S;
    for (int64_t t = r * g.Wo; t < (r + 1) * g.Wo; ++t) {
      const Tap<float> tap = make_tap(coords + 2 * t, g.H, g.W, g.C, g.padding);
      interpolate<float, CT>(tap, img, g.C, out + t * g.C);
      if (valid) valid[t] = inside(coords + 2 * t, g.H, g.W);
    }
  }
}

template <int CT> void coord_grad_rows(const SampleGeom& g, const float* image, const float* coords, const float* dout, float* dcoords) {
  const int64_t rows = int64_t(g.N) * g.Ho, S = int64_t(g.H) * g.W * g.C;
#pragma omp parallel for schedule(static)
  for (int64_t r = 0; r < rows; ++r) {
    const float* img = image + (r / g.Ho) * S;
    for (int64_t t = r * g.Wo; t < (r + 1) * g.Wo; ++t) {
      const Tap<float> tap = make_tap(coords + 2 * t, g.H, g.W, g.C, g.padding);
      coord_grad<float, CT>(tap, img, dout + t * g.C, g.C, dcoords + 2 * t);
    }
  }
}

// Bucket of a sample: y₀ + 1 ∈ [0, H] when some corner can be inside, else −1.
inline int bucket_of(const float* xy, const SampleGeom& g) {
  float m;
  const float x = pad_coord(xy[0], g.W, g.padding, m), y = pad_coord(xy[1], g.H, g.padding, m);
  const int x0 = int(std::floor(x)), y0 = int(std::floor(y));
  if (x0 < -1 || x0 > g.W - 1 || y0 < -1 || y0 > g.H - 1) return -1;
  return y0 + 1;
}

constexpr int kBandRows = 8;

template <int CT> inline void add_corner(float* dst, float wt, const float* go, int C) {
  const int CC = CT > 0 ? CT : C;
  for (int c = 0; c < CC; ++c) dst[c] += wt * go[c];
}

template <int CT>
void image_grad(const SampleGeom& g, const float* coords, const float* dout, float* dimage) {
  const int64_t P = int64_t(g.Ho) * g.Wo, S = int64_t(g.H) * g.W * g.C;
  const int B = g.H + 1;  // buckets per image
  static thread_local std::vector<int32_t> order;
  static thread_local std::vector<int64_t> start;
  order.resize(size_t(g.N) * P);
  start.resize(size_t(g.N) * (B + 1));
  int32_t* ord = order.data();
  int64_t* st = start.data();

#pragma omp parallel for schedule(static)
  for (int n = 0; n < g.N; ++n) {
    const float* xy = coords + 2 * n * P;
    int64_t* s = st + int64_t(n) * (B + 1);
    std::fill(s, s + B + 1, 0);
    for (int64_t q = 0; q < P; ++q) {
      const int b = bucket_of(xy + 2 * q, g);
      if (b >= 0) ++s[b + 1];
    }
    for (int b = 0; b < B; ++b) s[b + 1] += s[b];
    std::vector<int64_t> pos(s, s + B);
    int32_t* o = ord + n * P;
    for (int64_t q = 0; q < P; ++q) {
      const int b = bucket_of(xy + 2 * q, g);
      if (b >= 0) o[pos[b]++] = int32_t(q);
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
    for (int y0 = r0 - 1; y0 < r1; ++y0) {
      const bool north = y0 >= r0, south = y0 + 1 < r1;
      for (int64_t i = s[y0 + 1]; i < s[y0 + 2]; ++i) {
        const int64_t q = o[i];
        const Tap<float> tap = make_tap(xy + 2 * q, g.H, g.W, g.C, g.padding);
        const float* gq = go + q * g.C;
        if (north) {
          add_corner<CT>(dimg + tap.off[0], tap.wt[0], gq, g.C);
          add_corner<CT>(dimg + tap.off[1], tap.wt[1], gq, g.C);
        }
        if (south) {
          add_corner<CT>(dimg + tap.off[2], tap.wt[2], gq, g.C);
          add_corner<CT>(dimg + tap.off[3], tap.wt[3], gq, g.C);
        }
      }
    }
  }
}

template <template <int> class F, class... A> void by_channels(int C, A&&... a) {
  if (C == 1) F<1>::run(a...);
  else if (C == 3) F<3>::run(a...);
  else F<0>::run(a...);
}

template <int CT> struct Forward {
  static void run(const SampleGeom& g, const float* i, const float* c, float* o, float* v) { forward_rows<CT>(g, i, c, o, v); }
};
template <int CT> struct CoordGrad {
  static void run(const SampleGeom& g, const float* i, const float* c, const float* d, float* dc) {
    coord_grad_rows<CT>(g, i, c, d, dc);
  }
};
template <int CT> struct ImageGrad {
  static void run(const SampleGeom& g, const float* c, const float* d, float* di) { image_grad<CT>(g, c, d, di); }
};

}  // namespace

void grid_sample(const SampleGeom& g, const float* image, const float* coords, float* out, float* valid) {
  check_sample_geom(g, "grid_sample");
  by_channels<Forward>(g.C, g, image, coords, out, valid);
}

void grid_sample_backward(const SampleGeom& g, const float* image, const float* coords, const float* dout,
                          float* dimage, float* dcoords) {
  check_sample_geom(g, "grid_sample_backward");
  if (dimage) by_channels<ImageGrad>(g.C, g, coords, dout, dimage);
  if (dcoords) by_channels<CoordGrad>(g.C, g, image, coords, dout, dcoords);
}

#define MONDI_INSTANTIATE(T)                                                                          \
  template void grid_sample_ref<T>(const SampleGeom&, const T*, const T*, T*, T*);                   \
  template void grid_sample_backward_ref<T>(const SampleGeom&, const T*, const T*, const T*, T*, T*);
MONDI_INSTANTIATE(float)
MONDI_INSTANTIATE(double)
#undef MONDI_INSTANTIATE

}  // namespace mondi::kernels
