#pragma once
// Register-tiled micro-kernels shared by gemm.cpp and the implicit-GEMM convolutions.
//
// One call computes a tile of MR rows by NR = NV·L columns (L = SIMD width) held in MR·NV vector
// registers:   C[m][n] (+)= Σ_k A[m][k] · B[k][n],   k summed in ascending order with one FMA per term.
// B is always a packed panel [K][NR] (zero padded past the matrix edge). A is read either
//   - through row pointers, per segment s of k: A[m][k0_s + j] = a[s][m][j], j < len_s
//     (so a convolution reads the image in place: a segment is one tap, or one kernel row of taps), or
//   - from a packed panel [K][MR].
// The same source compiles to AVX-512 (32 registers, L = 16), AVX2 (16 registers, L = 8) or SSE.
#include <xsimd/xsimd.hpp>

#include "kernels/epilogue.h"
#include "kernels/simd_fma.h"

#include <algorithm>
#include <vector>

namespace mondi::kernels::detail {

using vfloat = xsimd::batch<float>;
constexpr int L = int(vfloat::size);
constexpr int kVecRegs = L >= 16 ? 32 : 16;
constexpr int kMaxNV = 3;
// Rows of the register tile for an NV-vector panel: MR·NV accumulators + NV B vectors + 1 broadcast
// fit the register file. One-vector panels stop at 12 rows: with 16 the row pointers spill and the
// kernel measured ~15% slower (16→16 3×3 conv, AVX-512).
constexpr int mr_for(int nv) {
  return kVecRegs == 32 ? (nv == 3 ? 8 : 12) : (nv == 3 ? 4 : nv == 2 ? 6 : 8);
}
constexpr int kMaxMR = std::max(mr_for(1), std::max(mr_for(2), mr_for(3)));

// A column panel of the output: columns [n0, n0 + ncols) computed with nv vectors (ncols ≤ nv·L).
struct Panel {
  int n0, ncols, nv;
  int nr() const { return nv * L; }
  int mr() const { return mr_for(nv); }
};

// Splits N columns into panels of at most kMaxNV vectors, preferring equal full panels.
inline std::vector<Panel> make_panels(int N) {
  std::vector<Panel> out;
  int nvec = (N + L - 1) / L;
  int step = nvec % 3 == 0 ? 3 : nvec % 2 == 0 ? 2 : 3;
  int n0 = 0;
  while (n0 < N) {
    int rem = (N - n0 + L - 1) / L;
    int nv = rem == 4 ? 2 : (rem < step ? rem : step);
    int nc = nv * L < N - n0 ? nv * L : N - n0;
    out.push_back({n0, nc, nv});
    n0 += nc;
  }
  return out;
}

// φ(r) lane by lane, the same operations as Epilogue::apply.
inline vfloat activate(const Epilogue& e, vfloat r) {
  if (e.kind == Epilogue::Kind::None) return r;
  const vfloat neg = e.kind == Epilogue::Kind::Leaky ? vfloat(float(e.slope)) * r : vfloat(0.f);
  return xsimd::select(r > vfloat(0.f), r, neg);
}

// c[m][n] = φ((accumulate ? c[m][n] : 0) + acc[m][n]).
// Always inlined: the accumulators must stay in registers, which they cannot when their array is passed
// to a function that is not inlined.
template <int MR, int NV>
[[gnu::always_inline]] inline void store_tile(vfloat (&acc)[MR][NV], float* const* c, int mrows, int ncols, bool accumulate,
                       const Epilogue& ep) {
  constexpr int NR = NV * L;
  if (ncols == NR) {
    for (int m = 0; m < mrows; ++m)
      for (int v = 0; v < NV; ++v) {
        float* p = c[m] + v * L;
        vfloat r = acc[m][v];
        if (accumulate) r = vfloat::load_unaligned(p) + r;
        activate(ep, r).store_unaligned(p);
      }
    return;
  }
  alignas(64) float t[NR];
  for (int m = 0; m < mrows; ++m) {
    for (int v = 0; v < NV; ++v) acc[m][v].store_aligned(t + v * L);
    float* p = c[m];
    if (accumulate)
      for (int n = 0; n < ncols; ++n) p[n] = ep.apply(p[n] + t[n]);
    else
      for (int n = 0; n < ncols; ++n) p[n] = ep.apply(t[n]);
  }
}

// A through row pointers: a[s·MR + m] points at len[s] floats of row m in segment s.
// The micro-kernels are never inlined into their callers: each keeps its own register allocation, so a
// kernel's speed cannot depend on how much surrounding code a caller has (measured: inlined into the
// convolution's backward-weights loop, the accumulators were spilled and the pass ran at half speed).
template <int MR, int NV>
[[gnu::noinline]] void ukr_rows(int nseg, const int* len, const float* const* a, const float* b, float* const* c, int mrows,
              int ncols, bool accumulate, const Epilogue& ep) {
  constexpr int NR = NV * L;
  vfloat acc[MR][NV];
#pragma GCC unroll 16
  for (int m = 0; m < MR; ++m)
#pragma GCC unroll 3
    for (int v = 0; v < NV; ++v) acc[m][v] = vfloat(0.f);
  for (int s = 0; s < nseg; ++s) {
    const float* ap[MR];
#pragma GCC unroll 16
    for (int m = 0; m < MR; ++m) ap[m] = a[s * MR + m];
    const int n = len[s];
    for (int k = 0; k < n; ++k) {
      vfloat bv[NV];
#pragma GCC unroll 3
      for (int v = 0; v < NV; ++v) bv[v] = vfloat::load_aligned(b + v * L);
#pragma GCC unroll 16
      for (int m = 0; m < MR; ++m) {
        vfloat av(ap[m][k]);
#pragma GCC unroll 3
        for (int v = 0; v < NV; ++v) acc[m][v] = fmadd(av, bv[v], acc[m][v]);
      }
      b += NR;
    }
  }
  store_tile<MR, NV>(acc, c, mrows, ncols, accumulate, ep);
}

// A from a packed panel: row m of step k at a[k·astride + m] (astride ≥ MR). B row k (NR floats) is
// brow(k): a packed panel [K][NR] (ukr_packed, aligned loads), or one pointer per step read in place
// (ukr_packed_bptr, unaligned loads; the patch rows of a convolution's input).
template <int MR, int NV, bool Aligned, class BRow>
[[gnu::always_inline]] inline void ukr_packed_a(int K, const float* a, int astride, BRow brow, float* const* c, int mrows, int ncols,
                         bool accumulate, const Epilogue& ep) {
  vfloat acc[MR][NV];
#pragma GCC unroll 16
  for (int m = 0; m < MR; ++m)
#pragma GCC unroll 3
    for (int v = 0; v < NV; ++v) acc[m][v] = vfloat(0.f);
  for (int k = 0; k < K; ++k) {
    const float* bk = brow(k);
    vfloat bv[NV];
#pragma GCC unroll 3
    for (int v = 0; v < NV; ++v) bv[v] = Aligned ? vfloat::load_aligned(bk + v * L) : vfloat::load_unaligned(bk + v * L);
#pragma GCC unroll 16
    for (int m = 0; m < MR; ++m) {
      vfloat av(a[m]);
#pragma GCC unroll 3
      for (int v = 0; v < NV; ++v) acc[m][v] = fmadd(av, bv[v], acc[m][v]);
    }
    a += astride;
  }
  store_tile<MR, NV>(acc, c, mrows, ncols, accumulate, ep);
}

template <int MR, int NV>
[[gnu::noinline]] void ukr_packed(int K, const float* a, int astride, const float* b, float* const* c, int mrows, int ncols,
                bool accumulate, const Epilogue& ep) {
  ukr_packed_a<MR, NV, true>(K, a, astride, [b](int k) { return b + long(k) * NV * L; }, c, mrows, ncols, accumulate,
                             ep);
}

template <int MR, int NV>
[[gnu::noinline]] void ukr_packed_bptr(int K, const float* a, int astride, const float* const* b, float* const* c, int mrows,
                     int ncols, bool accumulate) {
  ukr_packed_a<MR, NV, false>(K, a, astride, [b](int k) { return b[k]; }, c, mrows, ncols, accumulate, Epilogue{});
}

inline void run_rows(const Panel& p, int nseg, const int* len, const float* const* a, const float* b,
                     float* const* c, int mrows, bool accumulate, const Epilogue& ep = {}) {
  switch (p.nv) {
    case 1: ukr_rows<mr_for(1), 1>(nseg, len, a, b, c, mrows, p.ncols, accumulate, ep); break;
    case 2: ukr_rows<mr_for(2), 2>(nseg, len, a, b, c, mrows, p.ncols, accumulate, ep); break;
    default: ukr_rows<mr_for(3), 3>(nseg, len, a, b, c, mrows, p.ncols, accumulate, ep); break;
  }
}

inline void run_packed(const Panel& p, int K, const float* a, int astride, const float* b, float* const* c,
                       int mrows, bool accumulate, const Epilogue& ep = {}) {
  switch (p.nv) {
    case 1: ukr_packed<mr_for(1), 1>(K, a, astride, b, c, mrows, p.ncols, accumulate, ep); break;
    case 2: ukr_packed<mr_for(2), 2>(K, a, astride, b, c, mrows, p.ncols, accumulate, ep); break;
    default: ukr_packed<mr_for(3), 3>(K, a, astride, b, c, mrows, p.ncols, accumulate, ep); break;
  }
}

// The rows a tile of `rows` rows is computed with by run_packed_bptr: the panel's MR, or, for a short
// tile, the smallest of 1, 2 and 4 that holds it, so that few FMAs go to rows that are not stored. A row's
// sums do not depend on the tile's height, so neither do the bits.
inline int tile_height(const Panel& p, int rows) {
  const int mr = p.mr();
  return rows >= mr ? mr : rows <= 1 ? 1 : rows <= 2 ? 2 : rows <= 4 && mr > 4 ? 4 : mr;
}

template <int NV>
inline void run_packed_bptr_nv(int height, int K, const float* a, int astride, const float* const* b,
                               float* const* c, int mrows, int ncols, bool accumulate) {
  switch (height) {
    case 1: ukr_packed_bptr<1, NV>(K, a, astride, b, c, mrows, ncols, accumulate); break;
    case 2: ukr_packed_bptr<2, NV>(K, a, astride, b, c, mrows, ncols, accumulate); break;
    case 4: ukr_packed_bptr<4, NV>(K, a, astride, b, c, mrows, ncols, accumulate); break;
    default: ukr_packed_bptr<mr_for(NV), NV>(K, a, astride, b, c, mrows, ncols, accumulate); break;
  }
}

// Reads rows [0, tile_height(p, mrows)) of a.
inline void run_packed_bptr(const Panel& p, int K, const float* a, int astride, const float* const* b,
                            float* const* c, int mrows, bool accumulate) {
  const int h = tile_height(p, mrows);
  switch (p.nv) {
    case 1: run_packed_bptr_nv<1>(h, K, a, astride, b, c, mrows, p.ncols, accumulate); break;
    case 2: run_packed_bptr_nv<2>(h, K, a, astride, b, c, mrows, p.ncols, accumulate); break;
    default: run_packed_bptr_nv<3>(h, K, a, astride, b, c, mrows, p.ncols, accumulate); break;
  }
}

// Rows packed together so that every panel's register tile can take a slice (a multiple of every MR).
constexpr int kPackRows = kVecRegs == 32 ? 48 : 24;

// dst[0, n) = src[0, n).
inline void copy_floats(float* dst, const float* src, int n) {
  int j = 0;
  for (; j + L <= n; j += L) vfloat::load_unaligned(src + j).store_unaligned(dst + j);
  for (; j < n; ++j) dst[j] = src[j];
}

// Packs columns [p.n0, p.n0 + p.ncols) of the K×N matrix B(k, n) = src[k·rs + n·cs] into dst [K][NR].
inline void pack_b(const Panel& p, int K, const float* src, long rs, long cs, float* dst) {
  const int nr = p.nr();
  for (int k = 0; k < K; ++k) {
    const float* s = src + k * rs + p.n0 * cs;
    float* d = dst + long(k) * nr;
    int n = 0;
    if (cs == 1)
      for (; n < p.ncols; ++n) d[n] = s[n];
    else
      for (; n < p.ncols; ++n) d[n] = s[n * cs];
    for (; n < nr; ++n) d[n] = 0.f;
  }
}

}  // namespace mondi::kernels::detail
