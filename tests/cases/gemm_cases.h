#pragma once
// The one case list of the packed SGEMM (kernels/gemm.h), C (+)= A·B with A M×K and B K×N. Every consumer
// reads it from here:
//   kGemmTest     tests/test_gemm.cpp: NN, TN and NT forms, with and without accumulation, against the
//                 double reference (edge shapes: 1s, primes, K = 0, K longer than one block);
//   kGemmExact    the same forms exactly on small integers against the float reference;
//   kGemmThreads  bitwise equal for 1 and 2 threads;
//   kGemmBench    bench/bench_conv.cpp: square sizes and the im2col shapes of two 3×3 convs (256→256 at
//                 56×144 and 64→64 at 112×288).
// The micro-kernels themselves are tested tile by tile in tests/test_gemm_microkernel.cpp.
#include <vector>

#include "tests/cases/case_table.h"

namespace mondi::cases {

enum GemmUse : unsigned { kGemmTest = 1, kGemmExact = 2, kGemmThreads = 4, kGemmBench = 8 };

struct GemmCase {
  int M, N, K;
  unsigned uses;
};

inline constexpr GemmCase kGemmCases[] = {
    {1, 1, 1, kGemmTest},        {1, 17, 5, kGemmTest},      {7, 9, 3, kGemmTest},      {17, 1, 33, kGemmTest},
    {16, 16, 16, kGemmTest},     {33, 47, 19, kGemmTest},    {48, 48, 0, kGemmTest},    {95, 97, 130, kGemmTest},
    {200, 65, 77, kGemmTest},    {13, 129, 250, kGemmTest},  {3, 200, 2, kGemmTest},    {101, 33, 1, kGemmTest},
    {37, 50, 64, kGemmExact},    {5, 3, 300, kGemmExact},    {301, 77, 150, kGemmThreads},
    {256, 256, 256, kGemmBench}, {1024, 1024, 1024, kGemmBench},
    {8064, 256, 2304, kGemmBench}, {32256, 64, 576, kGemmBench},
};

inline std::vector<GemmCase> gemm_cases(GemmUse use) { return rows_with(kGemmCases, use); }

}  // namespace mondi::cases
