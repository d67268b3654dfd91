#include "kernels/gemm.h"

#include <omp.h>

#include <algorithm>

#include <stdexcept>
#include <string>
#include <vector>

#include "kernels/gemm_microkernel.h"
#include "kernels/scratch.h"

namespace mondi::kernels {

using namespace detail;

namespace {

// Output rows per parallel work item (a multiple of every MR), so the split depends only on the shape.
// A narrow product takes several such blocks per item, at least kMinItemMacs multiply-adds, so that
// handing the items out does not cost more than computing them.
constexpr int kRowBlock = 96;
constexpr long kMinItemMacs = 1L << 15;

void check(int M, int N, int K, const void* A, int lda, int amin, const void* B, int ldb, int bmin,
           const void* C, int ldc, const char* who) {
  if (M < 0 || N < 0 || K < 0 || lda < amin || ldb < bmin || ldc < N || lda < 1 || ldb < 1 || ldc < 1 ||
      (M && N && K && (!A || !B)) || (M && N && !C))
    throw std::invalid_argument(std::string(who) + ": invalid arguments M=" + std::to_string(M) +
                                " N=" + std::to_string(N) + " K=" + std::to_string(K) + " lda=" +
                                std::to_string(lda) + " ldb=" + std::to_string(ldb) +
                                " ldc=" + std::to_string(ldc));
}

// C (+)= A·B with A(m,k) = A[m·ars + k·acs] and B(k,n) = B[k·brs + n·bcs].
void gemm_driver(int M, int N, int K, const float* A, long ars, long acs, const float* B, long brs, long bcs,
                 float* C, int ldc, bool accumulate, const Epilogue& ep = {}) {
  if (M == 0 || N == 0) return;
  const std::vector<Panel> panels = make_panels(N);
  const int np = int(panels.size());
  std::vector<long> off(np + 1, 0);
  for (int p = 0; p < np; ++p) off[p + 1] = off[p] + long(K) * panels[p].nr();
  float* bpack = thread_scratch(ScratchSlot::GemmPackedB).get(size_t(off[np]) + 1);
  const double work = double(M) * N * K;
#pragma omp parallel for schedule(static) if (work > 1e5 && np > 1)
  for (int p = 0; p < np; ++p) pack_b(panels[p], K, B, brs, bcs, bpack + off[p]);

  const long per_row = std::max(1L, long(N) * K);
  const int rb = int((kMinItemMacs / per_row / kRowBlock + 1) * kRowBlock);
  const int nblk = (M + rb - 1) / rb;
  const bool rows = acs == 1;
#pragma omp parallel for schedule(dynamic, 1) if (work > 1e5)
  for (int it = 0; it < nblk * np; ++it) {
    const int blk = it / np;
    const Panel& pn = panels[it % np];
    const int mr = pn.mr();
    const float* a[kMaxMR];
    float* c[kMaxMR];
    float* apack = rows ? nullptr : thread_scratch(ScratchSlot::GemmPackedA).get(size_t(K) * mr + 1);
    const int mend = std::min(M, (blk + 1) * rb);
    for (int m0 = blk * rb; m0 < mend; m0 += mr) {
      const int mrows = std::min(mr, mend - m0);
      for (int m = 0; m < mr; ++m) {
        const int mm = m < mrows ? m0 + m : m0;
        a[m] = A + mm * ars;
        c[m] = C + long(mm) * ldc + pn.n0;
      }
      if (rows) {
        run_rows(pn, 1, &K, a, bpack + off[it % np], c, mrows, accumulate, ep);
      } else {
        for (int k = 0; k < K; ++k) {
          float* d = apack + long(k) * mr;
          if (ars == 1) {
            const float* s = A + k * acs + m0;
            int m = 0;
            for (; m < mrows; ++m) d[m] = s[m];
            for (; m < mr; ++m) d[m] = 0.f;
          } else {
            for (int m = 0; m < mr; ++m) d[m] = m < mrows ? a[m][k * acs] : 0.f;
          }
        }
        run_packed(pn, K, apack, mr, bpack + off[it % np], c, mrows, accumulate, ep);
      }
    }
  }
}

}  // namespace

void sgemm(int M, int N, int K, const float* A, int lda, const float* B, int ldb, float* C, int ldc,
           bool accumulate, const Epilogue& ep) {
  check(M, N, K, A, lda, K, B, ldb, N, C, ldc, "sgemm");
  gemm_driver(M, N, K, A, lda, 1, B, ldb, 1, C, ldc, accumulate, ep);
}

void sgemm_tn(int M, int N, int K, const float* A, int lda, const float* B, int ldb, float* C, int ldc,
              bool accumulate) {
  check(M, N, K, A, lda, M, B, ldb, N, C, ldc, "sgemm_tn");
  gemm_driver(M, N, K, A, 1, lda, B, ldb, 1, C, ldc, accumulate);
}

void sgemm_nt(int M, int N, int K, const float* A, int lda, const float* B, int ldb, float* C, int ldc,
              bool accumulate) {
  check(M, N, K, A, lda, K, B, ldb, K, C, ldc, "sgemm_nt");
  gemm_driver(M, N, K, A, lda, 1, B, 1, ldb, C, ldc, accumulate);
}

template <class T>
void gemm_ref(int M, int N, int K, const T* A, int lda, bool transA, const T* B, int ldb, bool transB, T* C,
              int ldc, bool accumulate) {
  check(M, N, K, A, lda, transA ? M : K, B, ldb, transB ? K : N, C, ldc, "gemm_ref");
  for (int m = 0; m < M; ++m)
    for (int n = 0; n < N; ++n) {
      T s = 0;
      for (int k = 0; k < K; ++k)
        s += (transA ? A[long(k) * lda + m] : A[long(m) * lda + k]) *
             (transB ? B[long(n) * ldb + k] : B[long(k) * ldb + n]);
      T& c = C[long(m) * ldc + n];
      c = accumulate ? c + s : s;
    }
}

template void gemm_ref<float>(int, int, int, const float*, int, bool, const float*, int, bool, float*, int, bool);
template void gemm_ref<double>(int, int, int, const double*, int, bool, const double*, int, bool, double*, int,
                               bool);

}  // namespace mondi::kernels
