#pragma once
// The one case list of the convolution area. Every consumer reads it from here:
//   kKernelTest  tests/test_conv_kernels.cpp: fast kernels against the reference (random values, and
//                exactly on small integers), the fused activation;
//   kGradCheck   tests/test_ops_grad.cpp: the float64 conv2d op against central differences;
//   kGolden      tests/test_conv_golden.cpp against PyTorch; tools/golden_conv.py parses this file to
//                write those fixtures;
//   kBench       bench/bench_conv.cpp, and bench/torch_conv.py (which parses this file) for PyTorch.
// Keep one case per line in the form below: the Python scripts read the lines with a regular expression.
#include <string>
#include <vector>

#include "tests/cases/case_table.h"

#include "kernels/conv2d.h"

namespace mondi::cases {

enum ConvUse : unsigned { kKernelTest = 1, kGradCheck = 2, kGolden = 4, kBench = 8 };

struct ConvCase {
  const char* name;  // "" for cases known only by their geometry
  int N, H, W, Cin, Cout, KH, KW, stride, pad, groups;
  unsigned uses;
};

// name N H W Cin Cout KH KW stride pad groups uses
inline constexpr ConvCase kConvCases[] = {
    // fast against reference, exactly on small integers, and the fused activation
    {"", 1, 7, 9, 3, 5, 3, 3, 1, 1, 1, kKernelTest},
    {"", 2, 7, 9, 5, 3, 3, 3, 2, 1, 1, kKernelTest},
    {"", 1, 7, 9, 3, 48, 3, 3, 1, 1, 1, kKernelTest},
    {"", 2, 9, 7, 16, 16, 3, 3, 1, 1, 1, kKernelTest},
    {"", 1, 11, 13, 48, 40, 3, 3, 2, 1, 1, kKernelTest},
    {"", 2, 7, 9, 4, 6, 1, 1, 1, 0, 1, kKernelTest},
    {"", 1, 7, 9, 5, 7, 1, 1, 2, 0, 1, kKernelTest},
    // kernels smaller than the stride: stride-phase classes without taps, zeroed by backward-data
    {"", 1, 10, 11, 4, 6, 2, 2, 3, 1, 1, kKernelTest},
    {"", 2, 8, 10, 4, 6, 1, 1, 2, 0, 2, kKernelTest},
    {"", 1, 7, 9, 3, 5, 5, 5, 1, 2, 1, kKernelTest},
    {"", 1, 9, 11, 3, 4, 7, 7, 2, 3, 1, kKernelTest},
    {"", 2, 7, 9, 6, 9, 3, 3, 1, 1, 3, kKernelTest},
    {"", 1, 8, 10, 4, 8, 3, 3, 2, 1, 2, kKernelTest},
    {"", 2, 7, 9, 5, 5, 3, 3, 1, 1, 5, kKernelTest},
    {"", 1, 7, 9, 20, 20, 3, 3, 2, 1, 20, kKernelTest},
    {"", 1, 9, 7, 17, 17, 5, 5, 1, 2, 17, kKernelTest},
    {"", 1, 7, 9, 3, 5, 3, 3, 1, 0, 1, kKernelTest},
    {"", 1, 6, 6, 3, 5, 4, 4, 2, 1, 1, kKernelTest},
    {"", 1, 7, 9, 35, 64, 3, 3, 1, 1, 1, kKernelTest},
    {"", 1, 10, 11, 3, 5, 3, 3, 3, 1, 1, kKernelTest},
    {"", 1, 5, 6, 2, 3, 3, 3, 1, 2, 1, kKernelTest},
    {"", 1, 7, 9, 3, 5, 1, 1, 1, 1, 1, kKernelTest},
    {"", 3, 5, 7, 7, 33, 3, 3, 1, 1, 1, kKernelTest},
    {"", 1, 7, 9, 3, 5, 3, 5, 1, 1, 1, kKernelTest},
    {"", 1, 7, 9, 64, 16, 3, 3, 2, 1, 1, kKernelTest},
    // wide rows, so whole row tiles lie inside the image (the contiguous kernel-row segments)
    {"", 1, 5, 40, 16, 16, 3, 3, 1, 1, 1, kKernelTest},
    {"", 1, 4, 50, 3, 48, 3, 3, 1, 1, 1, kKernelTest},
    {"", 2, 6, 64, 5, 20, 3, 3, 2, 1, 1, kKernelTest},
    {"", 1, 5, 70, 12, 24, 5, 5, 1, 2, 1, kKernelTest},
    {"", 1, 4, 66, 8, 8, 3, 3, 2, 1, 1, kKernelTest},
    // stride 1 with at most 16 output (forward) or input (backward-data) channels: the tap-column path
    // (conv2d_tap_columns.h) on one-pixel-wide and one-row images, and a kernel wider than the image
    {"", 1, 3, 1, 4, 6, 3, 3, 1, 1, 1, kKernelTest},
    {"", 2, 1, 20, 16, 9, 3, 3, 1, 1, 1, kKernelTest},
    {"", 1, 4, 3, 5, 2, 3, 5, 1, 2, 1, kKernelTest},
    // stride-1 3×3 with at least 32 channels each way: Winograd F(2×2, 3×3) (conv2d_winograd.h), with
    // odd and even output sizes, pads 0 and 2, channels off the vector width, two tile blocks in a row
    {"", 2, 8, 10, 32, 48, 3, 3, 1, 1, 1, kKernelTest},
    {"", 1, 9, 7, 40, 33, 3, 3, 1, 0, 1, kKernelTest},
    {"", 1, 6, 5, 33, 32, 3, 3, 1, 2, 1, kKernelTest},
    {"", 1, 5, 130, 48, 36, 3, 3, 1, 1, 1, kKernelTest},
    // kernel rows longer than one vector: backward_weights reads the patch rows of x in place (the
    // sparse-to-dense pool's 10>8 with rows of 30 floats among them)
    {"", 1, 6, 40, 10, 8, 3, 3, 1, 1, 1, kKernelTest},
    {"", 2, 6, 7, 40, 24, 1, 1, 1, 0, 1, kKernelTest},
    {"", 1, 7, 9, 64, 50, 1, 1, 1, 0, 1, kKernelTest},
    {"", 2, 9, 11, 32, 7, 3, 3, 1, 1, 1, kKernelTest},
    {"", 1, 9, 10, 16, 40, 3, 3, 2, 1, 1, kKernelTest},
    {"", 1, 6, 9, 24, 20, 5, 5, 1, 2, 1, kKernelTest},
    {"", 2, 5, 6, 48, 96, 3, 3, 2, 1, 1, kKernelTest},
    // ... with 12 output channels (dy in tiles of 8 and 4 rows), kernel rows of 192 and of 36 floats
    {"", 2, 9, 11, 64, 12, 3, 3, 1, 1, 1, kKernelTest},
    {"", 1, 6, 40, 12, 12, 3, 3, 1, 1, 1, kKernelTest},
    // 1×1 with 8, 4 or 2 output (forward, backward-weights) or input (backward-data) channels: the
    // lane-packed pointwise products (conv2d_pointwise.h), with odd pixel and channel counts, pixels in
    // several work items and weight-gradient blocks, and more input channels than one tile
    {"", 1, 5, 7, 7, 8, 1, 1, 1, 0, 1, kKernelTest},
    {"", 2, 9, 11, 8, 8, 1, 1, 1, 0, 1, kKernelTest},
    {"", 1, 40, 31, 8, 8, 1, 1, 1, 0, 1, kKernelTest},
    {"", 1, 7, 9, 19, 4, 1, 1, 1, 0, 1, kKernelTest},
    {"", 1, 6, 7, 4, 2, 1, 1, 1, 0, 1, kKernelTest},
    {"", 1, 13, 11, 2, 4, 1, 1, 1, 0, 1, kKernelTest},
    // 2x2 with padding 1: the output phases of conv2d_upsampled (tap columns for few channels, else direct, or
    // Winograd F(2x2, 2x2) once large enough)
    {"", 1, 9, 11, 6, 12, 2, 2, 1, 1, 1, kKernelTest},
    {"", 2, 5, 7, 16, 40, 2, 2, 1, 1, 1, kKernelTest},
    {"", 1, 12, 16, 64, 12, 2, 2, 1, 1, 1, kKernelTest},
    // float64 gradient checks of the conv2d op against central differences
    {"", 1, 7, 9, 3, 5, 3, 3, 1, 1, 1, kGradCheck},
    {"", 2, 7, 9, 3, 4, 3, 3, 2, 1, 1, kGradCheck},
    {"", 1, 6, 5, 4, 6, 3, 3, 1, 1, 2, kGradCheck},
    {"", 1, 7, 9, 5, 5, 3, 3, 2, 1, 5, kGradCheck},
    {"", 2, 5, 7, 3, 2, 1, 1, 1, 0, 1, kGradCheck},
    {"", 1, 7, 9, 3, 2, 1, 1, 2, 0, 1, kGradCheck},
    {"", 1, 9, 8, 2, 3, 5, 5, 1, 2, 1, kGradCheck},
    {"", 1, 11, 10, 2, 2, 7, 7, 2, 3, 1, kGradCheck},
    // PyTorch golden fixtures (tests/fixtures/conv/<name>_*.npy, written by tools/golden_conv.py)
    {"c3x3_3_48_s1", 1, 11, 13, 3, 48, 3, 3, 1, 1, 1, kGolden},
    {"c3x3_16_16_s1_n2", 2, 7, 9, 16, 16, 3, 3, 1, 1, 1, kGolden},
    {"c3x3_48_96_s2", 1, 9, 11, 48, 96, 3, 3, 2, 1, 1, kGolden},
    {"dw3x3_32_s2", 1, 11, 13, 32, 32, 3, 3, 2, 1, 32, kGolden},
    {"c1x1_51_48_s2", 1, 11, 13, 51, 48, 1, 1, 2, 0, 1, kGolden},
    {"c5x5_10_8_s1", 1, 11, 13, 10, 8, 5, 5, 1, 2, 1, kGolden},
    // benchmarks at the student's own sizes, batch 8 (bench/bench_conv.cpp, bench/torch_conv.py)
    {"conv3x3_3-48_s1_448x576", 8, 448, 576, 3, 48, 3, 3, 1, 1, 1, kBench},
    {"conv3x3_16-16_s1_448x576", 8, 448, 576, 16, 16, 3, 3, 1, 1, 1, kBench},
    {"conv3x3_48-96_s2_224x288", 8, 224, 288, 48, 96, 3, 3, 2, 1, 1, kBench},
    {"conv3x3_64-64_s1_112x144", 8, 112, 144, 64, 64, 3, 3, 1, 1, 1, kBench},
    {"conv3x3_128-128_s1_56x72", 8, 56, 72, 128, 128, 3, 3, 1, 1, 1, kBench},
    {"conv3x3_256-256_s1_28x36", 8, 28, 36, 256, 256, 3, 3, 1, 1, 1, kBench},
    {"dw3x3_192-192_s1_56x72", 8, 56, 72, 192, 192, 3, 3, 1, 1, 192, kBench},
    {"dw3x3_384-384_s2_56x72", 8, 56, 72, 384, 384, 3, 3, 2, 1, 384, kBench},
    {"conv1x1_99-96_s2_224x288", 8, 224, 288, 99, 96, 1, 1, 2, 0, 1, kBench},
    {"conv1x1_64-64_s1_112x144", 8, 112, 144, 64, 64, 1, 1, 1, 0, 1, kBench},
    // one sample of the student's deepest layers: its weight gradients are formed sample by sample
    {"conv3x3_768-256_s1_28x36_n1", 1, 28, 36, 768, 256, 3, 3, 1, 1, 1, kBench},
    {"conv3x3_384-128_s1_56x72_n1", 1, 56, 72, 384, 128, 3, 3, 1, 1, 1, kBench},
    // the full-resolution layers of one 480×640 student inference (batch 1): few channels, one sample
    {"conv3x3_3-48_s1_480x640_n1", 1, 480, 640, 3, 48, 3, 3, 1, 1, 1, kBench},
    {"conv3x3_48-48_s2_480x640_n1", 1, 480, 640, 48, 48, 3, 3, 2, 1, 1, kBench},
    {"conv3x3_8-16_s1_480x640_n1", 1, 480, 640, 8, 16, 3, 3, 1, 1, 1, kBench},
    {"conv3x3_64-12_s1_480x640_n1", 1, 480, 640, 64, 12, 3, 3, 1, 1, 1, kBench},
    {"conv3x3_12-12_s1_480x640_n1", 1, 480, 640, 12, 12, 3, 3, 1, 1, 1, kBench},
    {"conv3x3_12-1_s1_480x640_n1", 1, 480, 640, 12, 1, 3, 3, 1, 1, 1, kBench},
    {"conv3x3_10-8_s1_480x640_n1", 1, 480, 640, 10, 8, 3, 3, 1, 1, 1, kBench},
    {"conv1x1_8-8_s1_480x640_n1", 1, 480, 640, 8, 8, 1, 1, 1, 0, 1, kBench},
    {"conv1x1_16-1_s1_480x640_n1", 1, 480, 640, 16, 1, 1, 1, 1, 0, 1, kBench},
    // the decoder's two largest layers at 480×640, batch 1
    {"conv3x3_128-64_s1_240x320_n1", 1, 240, 320, 128, 64, 3, 3, 1, 1, 1, kBench},
    {"conv3x3_256-128_s1_120x160_n1", 1, 120, 160, 256, 128, 3, 3, 1, 1, 1, kBench},
};

inline kernels::ConvGeom geom_of(const ConvCase& c) {
  kernels::ConvGeom g;
  g.N = c.N, g.H = c.H, g.W = c.W, g.Cin = c.Cin, g.Cout = c.Cout, g.KH = c.KH, g.KW = c.KW;
  g.stride = c.stride, g.pad = c.pad, g.groups = c.groups;
  return g;
}

inline std::vector<ConvCase> conv_cases(ConvUse use) { return rows_with(kConvCases, use); }

}  // namespace mondi::cases
