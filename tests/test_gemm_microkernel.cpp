// The register-tiled micro-kernels (kernels/gemm_microkernel.h), called directly, tile by tile, against
// a scalar micro-kernel of the same contract:
//   C[m][n] = (accumulate ? C[m][n] : 0) + Σ_k A[m][k]·B[k][n], k ascending, one fused multiply-add per term,
// for m < mrows and n < ncols; nothing else of C may change. Edge families in the manner of XNNPACK's
// micro-kernel tests: every mrows = 1…MR, every ncols = 1…NR (make_panels splits N = NR+1…2NR−1 into such
// tiles), K = 1, 2 and a long K; A through row pointers (one or several segments) or from a packed panel;
// B packed or read in place through row pointers; C strided with sentinels around every tile.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include "engine/rng.h"
#include "kernels/gemm_microkernel.h"

using namespace mondi;
using namespace mondi::kernels;
using namespace mondi::kernels::detail;

namespace {

constexpr float kSentinel = -7777.f;
enum class Kernel { Rows1, Rows3, Packed, PackedBptr };

// A K×MR, B K×NR (packed, zero past ncols) and a strided C with sentinel padding around the tile.
struct Tile {
  int K, MR, NR, mrows, ncols, ldc;
  std::vector<float> A, B, C;  // A[k·MR + m], B[k·NR + n], C[(m + 1)·ldc + 1 + n]
  Tile(int k, int mr, int nr, int rows, int cols, uint64_t seed) : K(k), MR(mr), NR(nr), mrows(rows), ncols(cols) {
    ldc = nr + 5;
    Rng r(23, seed);
    A.resize(size_t(K) * MR), B.assign(size_t(K) * NR + L, 0.f), C.assign(size_t(MR + 2) * ldc, kSentinel);
    for (size_t i = 0; i < A.size(); ++i) A[i] = float(r.uniform(i, -1, 1));
    for (int kk = 0; kk < K; ++kk)
      for (int n = 0; n < ncols; ++n) B[size_t(kk) * NR + n] = float(r.uniform(1000000 + kk * NR + n, -1, 1));
    for (int m = 0; m < mrows; ++m)
      for (int n = 0; n < ncols; ++n) C[size_t(m + 1) * ldc + 1 + n] = float(r.uniform(2000000 + m * ldc + n, -1, 1));
  }
  float* c(int m) { return C.data() + size_t(m + 1) * ldc + 1; }
};

std::vector<float> scalar_reference(Tile t, bool accumulate) {
  for (int m = 0; m < t.mrows; ++m)
    for (int n = 0; n < t.ncols; ++n) {
      float s = 0.f;
      for (int k = 0; k < t.K; ++k) s = std::fma(t.A[size_t(k) * t.MR + m], t.B[size_t(k) * t.NR + n], s);
      float& o = t.c(m)[n];
      o = accumulate ? o + s : s;
    }
  return t.C;
}

template <int MR, int NV>
void run(Kernel kern, Tile& t, bool accumulate) {
  const Panel p{0, t.ncols, NV};
  float* c[kMaxMR];
  for (int m = 0; m < t.mrows; ++m) c[m] = t.c(m);
  if (kern == Kernel::Packed) {
    // 64-byte aligned copy of B: the packed kernel loads B with aligned loads.
    std::vector<float> store(t.B.size() + 16);
    float* b = reinterpret_cast<float*>((reinterpret_cast<uintptr_t>(store.data()) + 63) & ~uintptr_t(63));
    std::copy(t.B.begin(), t.B.end(), b);
    run_packed(p, t.K, t.A.data(), MR, b, c, t.mrows, accumulate);
  } else if (kern == Kernel::PackedBptr) {
    std::vector<const float*> rows(t.K);
    for (int k = 0; k < t.K; ++k) rows[k] = t.B.data() + size_t(k) * t.NR;
    run_packed_bptr(p, t.K, t.A.data(), MR, rows.data(), c, t.mrows, accumulate);
  } else {
    // A row-major per row (A_row[m][k]) read through segment pointers; Rows3 cuts k into three segments.
    std::vector<float> arow(static_cast<size_t>(MR) * t.K);
    for (int m = 0; m < MR; ++m)
      for (int k = 0; k < t.K; ++k) arow[size_t(m) * t.K + k] = t.A[size_t(k) * MR + m];
    std::vector<int> len;
    if (kern == Kernel::Rows1 || t.K < 3) len = {t.K};
    else len = {1, t.K / 2 - 1, t.K - t.K / 2};
    std::vector<const float*> a(len.size() * MR);
    int k0 = 0;
    for (size_t s = 0; s < len.size(); ++s) {
      for (int m = 0; m < MR; ++m) a[s * MR + m] = arow.data() + size_t(m) * t.K + k0;
      k0 += len[s];
    }
    std::vector<float> store(t.B.size() + 16);
    float* b = reinterpret_cast<float*>((reinterpret_cast<uintptr_t>(store.data()) + 63) & ~uintptr_t(63));
    std::copy(t.B.begin(), t.B.end(), b);
    run_rows(p, int(len.size()), len.data(), a.data(), b, c, t.mrows, accumulate);
  }
}

template <int NV>
void edge_family(Kernel kern) {
  constexpr int MR = mr_for(NV), NR = NV * L;
  uint64_t seed = 1;
  for (int K : {1, 2, 67})
    for (bool acc : {false, true})
      for (int mrows = 1; mrows <= MR; ++mrows)
        for (int ncols = 1; ncols <= NR; ++ncols) {
          if (mrows != 1 && mrows != MR && ncols != 1 && ncols != NR && ncols % L != 1) continue;
          Tile t(K, MR, NR, mrows, ncols, seed++);
          const std::vector<float> expect = scalar_reference(t, acc);
          run<MR, NV>(kern, t, acc);
          int bad = 0;
          for (size_t i = 0; i < t.C.size(); ++i) bad += !(t.C[i] == expect[i]);
          INFO("NV " << NV << " kernel " << int(kern) << " K " << K << " mrows " << mrows << " ncols " << ncols
                     << (acc ? " accumulate" : ""));
          CHECK(bad == 0);
        }
}

}  // namespace

TEST_CASE("micro-kernels equal the scalar micro-kernel on every tile edge, C strided with sentinels") {
  for (Kernel k : {Kernel::Rows1, Kernel::Rows3, Kernel::Packed, Kernel::PackedBptr}) {
    edge_family<1>(k);
    edge_family<2>(k);
    edge_family<3>(k);
  }
}

TEST_CASE("make_panels covers N = 1 … 2·NR−1 exactly once, with panels the micro-kernels take") {
  for (int N = 1; N < 2 * kMaxNV * L; ++N) {
    const std::vector<Panel> ps = make_panels(N);
    int next = 0;
    for (const Panel& p : ps) {
      CHECK(p.n0 == next);
      CHECK(p.ncols >= 1);
      CHECK(p.nv >= 1);
      CHECK(p.nv <= kMaxNV);
      CHECK(p.ncols <= p.nr());
      CHECK(p.ncols > (p.nv - 1) * L);  // no wholly empty vector
      next += p.ncols;
    }
    CHECK(next == N);
  }
}
