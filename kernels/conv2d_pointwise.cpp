#include "kernels/conv2d_pointwise.h"

#include <algorithm>
#include <stdexcept>
#include <string>
#if defined(__AVX__)
#include <immintrin.h>
#endif

#include "kernels/gemm_microkernel.h"
#include "kernels/scratch.h"

namespace mondi::kernels {

using namespace detail;

namespace {

constexpr int kTileVecs = 12;    // vectors of C per register tile (12·G rows)
constexpr int kBlockRows = 384;  // rows per parallel work item, a multiple of every tile (split by shape)

// upper[g] for 0 < g < G: the lanes of a vector of G rows that belong to rows ≥ g (lane j to row j / (L/G)).
template <int G>
struct RowLanes {
  xsimd::batch_bool<float> upper[G];
  RowLanes() {
    alignas(64) float row[L];
    for (int j = 0; j < L; ++j) row[j] = float(j / (L / G));
    const vfloat r = vfloat::load_aligned(row);
    for (int g = 1; g < G; ++g) upper[g] = r >= vfloat(float(g));
  }
};

// Rows [0, rows) of C, rows ≤ kTileVecs·G, from the packed B: bp[k·L + j] = B(k, j mod N). Vector r
// holds rows r·G .. r·G + G − 1; its lane j belongs to row r·G + j / N. A row past `rows` reads the
// last row (its lanes are computed and not stored).
template <int G>
[[gnu::noinline]] void narrow_tile(int rows, int K, const float* a, int lda, const float* bp, float* c,
                                   bool accumulate, const Epilogue& ep) {
  constexpr int N = L / G, R = kTileVecs;
  const RowLanes<G> lanes;
  const float* ar[R * G];
  for (int i = 0; i < R * G; ++i) ar[i] = a + long(std::min(i, rows - 1)) * lda;
  vfloat acc[R];
#pragma GCC unroll 12
  for (int r = 0; r < R; ++r) acc[r] = vfloat(0.f);
  for (int k = 0; k < K; ++k) {
    const vfloat bv = vfloat::load_aligned(bp + long(k) * L);
#pragma GCC unroll 12
    for (int r = 0; r < R; ++r) {
      vfloat av(ar[r * G][k]);
#pragma GCC unroll 4
      for (int g = 1; g < G; ++g) av = xsimd::select(lanes.upper[g], vfloat(ar[r * G + g][k]), av);
      acc[r] = fmadd(av, bv, acc[r]);
    }
  }
  alignas(64) float t[L];
  for (int r = 0; r < R && r * G < rows; ++r) {
    float* p = c + long(r) * L;
    if ((r + 1) * G <= rows) {
      vfloat v = acc[r];
      if (accumulate) v = vfloat::load_unaligned(p) + v;
      activate(ep, v).store_unaligned(p);
      continue;
    }
    acc[r].store_aligned(t);
    const int n = (rows - r * G) * N;
    for (int j = 0; j < n; ++j) p[j] = ep.apply(accumulate ? p[j] + t[j] : t[j]);
  }
}

// Lanes j = dy[j mod N]: one row of dy repeated across the vector.
template <int N>
inline vfloat repeat_row(const float* p) {
// (The masked forms with a full mask: GCC 12 warns about its own headers for the unmasked ones.)
#if defined(__AVX512F__)
  static_assert(L == 16);
#if defined(__AVX512DQ__)
  if constexpr (N == 8) return _mm512_maskz_broadcast_f32x8(0xFFFF, _mm256_loadu_ps(p));
#endif
  if constexpr (N == 4) return _mm512_maskz_broadcast_f32x4(0xFFFF, _mm_loadu_ps(p));
#elif defined(__AVX__)
  static_assert(L == 8);
  if constexpr (N == 4) return _mm256_broadcast_ps(reinterpret_cast<const __m128*>(p));
#endif
  alignas(64) float t[L];
  for (int j = 0; j < L; ++j) t[j] = p[j % N];
  return vfloat::load_aligned(t);
}

constexpr int kWgradVecs = 4;  // vectors of the weight gradient per tile (4·G input channels)

// Input channels [ci0, ci0 + 4·G) ∩ [0, Cin) of part; a channel past Cin reads channel Cin − 1 (its lanes
// are computed and not stored).
template <int G>
[[gnu::noinline]] void narrow_wgrad_tile(int M, int ci0, int Cin, const float* x, int ldx, const float* dy,
                                         float* part, bool accumulate) {
  constexpr int N = L / G, V = kWgradVecs;
  const RowLanes<G> lanes;
  int off[V * G];
  for (int i = 0; i < V * G; ++i) off[i] = std::min(ci0 + i, Cin - 1);
  vfloat acc[V];
#pragma GCC unroll 4
  for (int v = 0; v < V; ++v) acc[v] = vfloat(0.f);
  for (int m = 0; m < M; ++m) {
    const float* xm = x + long(m) * ldx;
    const vfloat b = repeat_row<N>(dy + long(m) * N);
#pragma GCC unroll 4
    for (int v = 0; v < V; ++v) {
      vfloat av(xm[off[v * G]]);
#pragma GCC unroll 4
      for (int g = 1; g < G; ++g) av = xsimd::select(lanes.upper[g], vfloat(xm[off[v * G + g]]), av);
      acc[v] = fmadd(av, b, acc[v]);
    }
  }
  alignas(64) float t[L];
  for (int v = 0; v < V && ci0 + v * G < Cin; ++v) {
    float* p = part + long(ci0 + v * G) * N;
    if (ci0 + (v + 1) * G <= Cin) {
      vfloat r = acc[v];
      if (accumulate) r = vfloat::load_unaligned(p) + r;
      r.store_unaligned(p);
      continue;
    }
    acc[v].store_aligned(t);
    const int n = (Cin - ci0 - v * G) * N;
    for (int j = 0; j < n; ++j) p[j] = accumulate ? p[j] + t[j] : t[j];
  }
}

}  // namespace

bool pointwise_narrow_fits(int N) { return N > 0 && L % N == 0 && (L / N == 2 || L / N == 4); }

void pointwise_narrow(int M, int N, int K, const float* A, int lda, const float* B, long brs, long bcs, float* C,
                      bool accumulate, const Epilogue& ep) {
  if (!pointwise_narrow_fits(N) || M < 0 || K < 1 || lda < K || (M && (!A || !B || !C)))
    throw std::invalid_argument("pointwise_narrow: invalid arguments M=" + std::to_string(M) + " N=" +
                                std::to_string(N) + " K=" + std::to_string(K) + " lda=" + std::to_string(lda));
  if (M == 0) return;
  const int G = L / N;
  float* bp = thread_scratch(ScratchSlot::PointwisePackedB).get(size_t(K) * L + 1);
  for (int k = 0; k < K; ++k)
    for (int j = 0; j < L; ++j) bp[long(k) * L + j] = B[k * brs + (j % N) * bcs];
  const int tile = kTileVecs * G, nblk = (M + kBlockRows - 1) / kBlockRows;
#pragma omp parallel for schedule(static) if (double(M) * N * K > 1e5)
  for (int blk = 0; blk < nblk; ++blk) {
    const int mend = std::min(M, (blk + 1) * kBlockRows);
    for (int m0 = blk * kBlockRows; m0 < mend; m0 += tile) {
      const int rows = std::min(tile, mend - m0);
      const float* a = A + long(m0) * lda;
      float* c = C + long(m0) * N;
      if (G == 2) narrow_tile<2>(rows, K, a, lda, bp, c, accumulate, ep);
      else narrow_tile<4>(rows, K, a, lda, bp, c, accumulate, ep);
    }
  }
}

void pointwise_narrow_wgrad(int M, int Cin, int N, const float* x, int ldx, const float* dy, float* part,
                            bool accumulate) {
  if (!pointwise_narrow_fits(N) || M < 0 || Cin < 1 || ldx < Cin || (M && (!x || !dy)) || !part)
    throw std::invalid_argument("pointwise_narrow_wgrad: invalid arguments M=" + std::to_string(M) + " Cin=" +
                                std::to_string(Cin) + " N=" + std::to_string(N) + " ldx=" + std::to_string(ldx));
  const int G = L / N;
  for (int ci0 = 0; ci0 < Cin; ci0 += kWgradVecs * G) {
    if (G == 2) narrow_wgrad_tile<2>(M, ci0, Cin, x, ldx, dy, part, accumulate);
    else narrow_wgrad_tile<4>(M, ci0, Cin, x, ldx, dy, part, accumulate);
  }
}

}  // namespace mondi::kernels
