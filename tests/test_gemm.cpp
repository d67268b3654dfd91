// SGEMM fast kernels (packed xsimd micro-kernel) against the plain reference loop.
#include <doctest/doctest.h>
#include <omp.h>

#include <cmath>
#include <cstring>
#include <stdexcept>
#include <vector>

#include "engine/rng.h"
#include "kernels/gemm.h"
#include "tests/cases/gemm_cases.h"

using namespace mondi;
using namespace mondi::kernels;

namespace {

std::vector<float> random_vec(size_t n, uint64_t stream, bool small_int) {
  Rng r(7, stream);
  std::vector<float> v(n);
  for (size_t i = 0; i < n; ++i) v[i] = small_int ? float(int(r.below(i, 7)) - 3) : float(r.uniform(i, -1, 1));
  return v;
}

enum class Form { NN, TN, NT };

// Runs the fast kernel for form f on an M×N×K problem with padded leading dimensions and checks it
// against gemm_ref<double> (or exactly against gemm_ref<float> for small integers).
void check_case(Form f, int M, int N, int K, bool accumulate, bool small_int, uint64_t seed) {
  const bool ta = f == Form::TN, tb = f == Form::NT;
  const int lda = (ta ? M : K) + 3, ldb = (tb ? K : N) + 1, ldc = N + 2;
  const int arows = ta ? K : M, brows = tb ? N : K;
  auto A = random_vec(size_t(arows) * lda + 1, seed * 3, small_int);
  auto B = random_vec(size_t(brows) * ldb + 1, seed * 3 + 1, small_int);
  auto C0 = random_vec(size_t(M) * ldc + 1, seed * 3 + 2, small_int);
  std::vector<float> C = C0;
  switch (f) {
    case Form::NN: sgemm(M, N, K, A.data(), lda, B.data(), ldb, C.data(), ldc, accumulate); break;
    case Form::TN: sgemm_tn(M, N, K, A.data(), lda, B.data(), ldb, C.data(), ldc, accumulate); break;
    case Form::NT: sgemm_nt(M, N, K, A.data(), lda, B.data(), ldb, C.data(), ldc, accumulate); break;
  }
  std::vector<double> Ad(A.begin(), A.end()), Bd(B.begin(), B.end()), Cd(C0.begin(), C0.end());
  gemm_ref<double>(M, N, K, Ad.data(), lda, ta, Bd.data(), ldb, tb, Cd.data(), ldc, accumulate);
  int bad = 0;
  for (int m = 0; m < M; ++m)
    for (int n = 0; n < ldc; ++n) {
      const size_t i = size_t(m) * ldc + n;
      if (n >= N) {  // padding columns are never written
        if (C[i] != C0[i]) ++bad;
        continue;
      }
      if (small_int) {
        if (double(C[i]) != Cd[i]) ++bad;
      } else if (std::abs(C[i] - Cd[i]) > 1e-5 * (1 + std::sqrt(double(K)))) {
        ++bad;
      }
    }
  INFO("form=" << int(f) << " M=" << M << " N=" << N << " K=" << K << " acc=" << accumulate);
  CHECK(bad == 0);
}

}  // namespace

TEST_CASE("sgemm matches the reference on random and edge shapes") {
  uint64_t seed = 1;
  for (const cases::GemmCase& s : cases::gemm_cases(cases::kGemmTest))
    for (Form f : {Form::NN, Form::TN, Form::NT})
      for (bool acc : {false, true}) check_case(f, s.M, s.N, s.K, acc, false, seed++);
}

TEST_CASE("sgemm is exact on small integers") {
  uint64_t seed = 100;
  for (Form f : {Form::NN, Form::TN, Form::NT})
    for (bool acc : {false, true})
      for (const cases::GemmCase& s : cases::gemm_cases(cases::kGemmExact))
        check_case(f, s.M, s.N, s.K, acc, true, seed++);
  // A hand-checked product.
  const float A[] = {1, 2, 3, 4, 5, 6};     // 2×3
  const float B[] = {1, 0, -1, 2, 3, 1};    // 3×2
  float C[] = {10, 20, 30, 40};
  sgemm(2, 2, 3, A, 3, B, 2, C, 2, true);
  CHECK(C[0] == 10 + 1 - 2 + 9);
  CHECK(C[1] == 20 + 0 + 4 + 3);
  CHECK(C[2] == 30 + 4 - 5 + 18);
  CHECK(C[3] == 40 + 0 + 10 + 6);
}

TEST_CASE("sgemm is bitwise independent of the thread count") {
  for (const cases::GemmCase& s : cases::gemm_cases(cases::kGemmThreads)) {
  const int M = s.M, N = s.N, K = s.K;
  auto A = random_vec(size_t(M) * K, 1, false), B = random_vec(size_t(K) * N, 2, false);
  std::vector<float> C1(size_t(M) * N), C2(size_t(M) * N);
  const int saved = omp_get_max_threads();
  omp_set_num_threads(1);
  sgemm(M, N, K, A.data(), K, B.data(), N, C1.data(), N, false);
  omp_set_num_threads(2);
  sgemm(M, N, K, A.data(), K, B.data(), N, C2.data(), N, false);
  omp_set_num_threads(saved);
  CHECK(std::memcmp(C1.data(), C2.data(), C1.size() * sizeof(float)) == 0);
  }
}

TEST_CASE("sgemm rejects bad arguments") {
  float a[4] = {}, b[4] = {}, c[4] = {};
  CHECK_THROWS_AS(sgemm(2, 2, 2, a, 1, b, 2, c, 2, false), std::invalid_argument);
  CHECK_THROWS_AS(sgemm(-1, 2, 2, a, 2, b, 2, c, 2, false), std::invalid_argument);
  CHECK_THROWS_AS(sgemm_nt(2, 2, 2, a, 2, b, 1, c, 2, false), std::invalid_argument);
}
