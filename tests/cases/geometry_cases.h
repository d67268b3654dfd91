#pragma once
// The case lists of the geometry kernels. Every consumer reads them from here.
//
// Pixel grids N×H×W of the per-pixel geometry kernels (kernels/reproject.h, kernels/backproject.h): the
// fast rigid reprojection, stereo coordinates and backprojection against their references, 1 against 2
// threads, and their float64 gradient checks, all in tests/test_geometry_kernels.cpp (kPixelTest); the
// PyTorch reprojection fixture of tools/golden_geometry.py (kPixelGolden, read by
// tests/test_geometry_golden.cpp).
//
// Bilinear sampling (kernels/grid_sample.h), an N×H×W×C source sampled at Ho×Wo points per image:
//   kKernelTest  tests/test_geometry_kernels.cpp: fast forward and both gradients against the reference,
//                1 against 2 threads (random coordinates; the tall images take the bucketed
//                image-gradient path);
//   kGradCheck   the float64 central-difference checks of the kernel (test_geometry_kernels.cpp) and of
//                the grid_sample op (tests/test_ops_geometry.cpp), each with both paddings;
//   kGridGolden  tools/golden_geometry.py writes the PyTorch grid-sample fixture at this shape
//                (tests/test_geometry_golden.cpp reads it);
//   kBench       bench/bench_geometry.cpp, whose other geometry benchmarks (reprojection, backprojection,
//                stereo) use the same N×H×W.
#include <vector>

#include "tests/cases/case_table.h"

namespace mondi::cases {

enum GridSampleUse : unsigned { kGridKernelTest = 1, kGridGradCheck = 2, kGridBench = 4, kGridGolden = 8 };

struct GridSampleCase {
  int N, H, W, C, Ho, Wo;
  unsigned uses;
};

enum PixelGridUse : unsigned { kPixelTest = 1, kPixelGolden = 2 };

struct PixelGridCase {
  int N, H, W;
  unsigned uses;
};

inline constexpr PixelGridCase kPixelGridCases[] = {
    {2, 7, 9, kPixelTest},  {1, 1, 17, kPixelTest}, {3, 13, 33, kPixelTest}, {1, 5, 1, kPixelTest},
    {3, 1, 1, kPixelTest},  {3, 13, 31, kPixelTest}, {2, 6, 8, kPixelGolden},
};

inline constexpr GridSampleCase kGridSampleCases[] = {
    {2, 7, 9, 3, 7, 9, kGridKernelTest},
    {1, 5, 6, 1, 9, 4, kGridKernelTest},
    {3, 11, 13, 5, 6, 17, kGridKernelTest},
    {1, 1, 1, 3, 2, 3, kGridKernelTest},
    {2, 33, 20, 2, 25, 19, kGridKernelTest},
    {2, 9, 40, 3, 7, 37, kGridKernelTest},
    {1, 6, 50, 4, 5, 48, kGridKernelTest},
    {2, 8, 35, 1, 8, 35, kGridKernelTest},
    {1, 7, 21, 6, 9, 33, kGridKernelTest},
    // tall images with random coordinates: the bucketed image-gradient path
    {1, 130, 9, 3, 20, 17, kGridKernelTest},
    {2, 140, 5, 1, 9, 8, kGridKernelTest},
    {1, 129, 6, 5, 7, 21, kGridKernelTest},
    // float64 gradient checks (some samples clamped or outside the image)
    {2, 5, 6, 1, 4, 7, kGridGradCheck},
    {2, 5, 6, 3, 4, 7, kGridGradCheck},
    {2, 5, 7, 3, 4, 6, kGridGolden},
    // the student's training crop, batch 8, warping an RGB view
    {8, 448, 576, 3, 448, 576, kGridBench},
};

inline std::vector<GridSampleCase> grid_sample_cases(GridSampleUse use) { return rows_with(kGridSampleCases, use); }
inline std::vector<PixelGridCase> pixel_grid_cases(PixelGridUse use) { return rows_with(kPixelGridCases, use); }

}  // namespace mondi::cases
