#pragma once
// The one case list of the large-window stride-1 pools (kernels/pool.h: max, min over non-zero), the
// sparse-to-dense module's pools. Every consumer reads it from here:
//   kPoolTest      tests/test_pool_kernels.cpp: fast values, source indices and backward equal the
//                  reference on tie-heavy data, for every window of kPoolWindows;
//   kPoolDepth     the same on real-valued sparse depth (negative and very large depths included);
//   kPoolThreads   1 against 2 threads;
//   kPoolGradCheck float64 central differences of the reference (test_pool_kernels.cpp) and of the pool
//                  ops (tests/test_ops_photometric.cpp) on tie-free data;
//   kPoolGolden    tools/golden_photometric.py writes the PyTorch pool fixtures at this shape and the
//                  windows of kPoolGoldenWindows (tests/test_photometric_golden.cpp reads them);
//   kPoolBench     bench/bench_photometric.cpp, with the windows of kPoolBenchWindows.
#include <vector>

#include "tests/cases/case_table.h"

namespace mondi::cases {

enum PoolUse : unsigned {
  kPoolTest = 1,
  kPoolDepth = 2,
  kPoolThreads = 4,
  kPoolGradCheck = 8,
  kPoolBench = 16,
  kPoolGolden = 32,
};

struct PoolCase {
  int N, H, W, C;
  unsigned uses;
};

inline constexpr PoolCase kPoolCases[] = {
    {1, 7, 9, 1, kPoolTest},   {2, 5, 3, 3, kPoolTest},     {1, 1, 1, 1, kPoolTest},  {2, 41, 37, 1, kPoolTest},
    {1, 70, 19, 2, kPoolTest}, {1, 33, 64, 1, kPoolTest},   {1, 40, 1, 1, kPoolTest}, {1, 1, 40, 3, kPoolTest},
    {2, 48, 53, 1, kPoolDepth}, {3, 75, 41, 2, kPoolThreads}, {2, 6, 7, 2, kPoolGradCheck}, {2, 7, 9, 2, kPoolGradCheck},
    {1, 40, 45, 1, kPoolGolden},
    // sparse depth at the student's training crop, batch 8
    {8, 448, 576, 1, kPoolBench},
};

// Windows (odd, in pixels): those of the kernel tests, of the gradient checks, the two the benchmark
// times (the smallest and the largest S2D pool of the VOID student), and those of the golden fixtures.
inline constexpr int kPoolWindows[] = {1, 3, 5, 7, 9, 15, 17, 29, 31};
inline constexpr int kPoolGradCheckWindows[] = {3, 5, 9, 11};
inline constexpr int kPoolBenchWindows[] = {15, 29};
inline constexpr int kPoolGoldenWindows[] = {5, 15, 29};

inline std::vector<PoolCase> pool_cases(PoolUse use) { return rows_with(kPoolCases, use); }

}  // namespace mondi::cases
