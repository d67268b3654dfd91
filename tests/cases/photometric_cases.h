#pragma once
// The one case list of the photometric kernels (kernels/ssim.h, kernels/photometric.h): image batches
// N×H×W×C. Every consumer reads it from here:
//   kSsimTest     tests/test_photometric_kernels.cpp: the fast SSIM forward and backward against the
//                 float64 reference, both scores (odd sizes, 1–5 channels, the 2-pixel minimum);
//   kSsimThreads  the same file: SSIM bitwise equal for 1 and 2 threads;
//   kGradCheck    float64 central differences of the SSIM reference (test_photometric_kernels.cpp) and of
//                 the ssim_residual op (tests/test_ops_photometric.cpp);
//   kLossTest     colour L1, smoothness and sparse L1: fast against reference, 1 against 2 threads, and
//                 their float64 gradient checks (test_photometric_kernels.cpp);
//   kPhotometricGolden  tools/golden_photometric.py writes the PyTorch SSIM fixture at this shape
//                 (tests/test_photometric_golden.cpp reads it);
//   kBench        bench/bench_photometric.cpp (all its kernels).
#include <vector>

#include "tests/cases/case_table.h"

namespace mondi::cases {

enum PhotometricUse : unsigned {
  kSsimTest = 1,
  kSsimThreads = 2,
  kGradCheck = 4,
  kLossTest = 8,
  kPhotometricBench = 16,
  kPhotometricGolden = 32,
};

struct ImageCase {
  int N, H, W, C;
  unsigned uses;
};

inline constexpr ImageCase kPhotometricCases[] = {
    {1, 2, 2, 3, kSsimTest},
    {2, 7, 9, 3, kSsimTest | kLossTest},
    {1, 5, 3, 5, kSsimTest},
    {2, 37, 41, 3, kSsimTest},
    {1, 70, 23, 1, kSsimTest},
    {1, 33, 64, 3, kSsimTest},
    {2, 2, 2, 1, kSsimTest},
    {1, 3, 17, 1, kSsimTest},
    {1, 40, 2, 1, kSsimTest},
    {1, 65, 3, 3, kSsimTest},
    {1, 13, 5, 1, kLossTest},
    {3, 6, 11, 5, kLossTest},
    {3, 45, 37, 3, kSsimThreads},
    {1, 2, 3, 3, kGradCheck},
    {2, 5, 7, 3, kGradCheck},
    {1, 4, 3, 5, kGradCheck},
    {2, 9, 11, 3, kPhotometricGolden},
    // the student's training crop, batch 8
    {8, 448, 576, 3, kPhotometricBench},
};

inline std::vector<ImageCase> photometric_cases(PhotometricUse use) { return rows_with(kPhotometricCases, use); }

}  // namespace mondi::cases
