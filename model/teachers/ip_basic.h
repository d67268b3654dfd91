#pragma once
// IP-Basic (Ku, Harakeh, Waslander, "In Defense of Classical Image Processing: Fast Depth Completion
// on the CPU", CRV 2018), the fast morphological pipeline as described in the paper. On the inverted
// depth a = D_max − z at measured pixels (0 elsewhere), so that max-filters prefer nearer depth:
//   1. dilation with the custom 5×5 diamond kernel;
//   2. small hole closure: morphological close (dilate then erode) with a full 5×5 kernel;
//   3. small hole fill: empty pixels (a < 0.1) take a 7×7 full-kernel dilation;
//   4. extension to the top of the frame: in each column the top-most value is copied upward;
//   5. large hole fill: empty pixels take a 31×31 full-kernel dilation;
//   6. 5×5 median blur, applied at non-empty pixels only (outlier removal);
//   7. 5×5 Gaussian blur (σ = 1.1, OpenCV's rule for σ = 0) at non-empty pixels, or a 5×5 bilateral
//      filter (σ_space = 2, σ_range = 1.5 m);
//   8. re-inversion z = D_max − a at non-empty pixels (D_max = 100 m).
// Not in the paper (option fill_remaining, on by default): pixels still empty after step 5 take the
// value of the nearest non-empty pixel (exact Euclidean, nearest_labels), so that the blurs of steps
// 6–7 never mix filled pixels with empty ones (which on the inverted map would produce depths near
// D_max) and the output is dense. With fill_remaining = false the pipeline is the paper's, and
// pixels still empty are 0 in the output.
// Borders: morphology ignores pixels outside the image, the median replicates the border, the
// Gaussian and the bilateral filter reflect it (x[-1] = x[1]), as OpenCV does.
// Sparse points at or beyond D_max − 0.1 m are treated as missing.
#include "engine/tensor.h"

namespace mondi::teachers {

struct IpBasicOptions {
  double max_depth = 100.0;
  int diamond_radius = 2;      // dilation kernel: |dx| + |dy| <= radius (2 → the paper's 5×5 diamond)
  int closing_size = 5;        // full square kernels, odd sizes
  int small_fill_size = 7;
  bool extend_to_top = true;
  int large_fill_size = 31;
  int large_fill_repeats = 1;  // how many times step 5 is applied
  int median_size = 5;         // 0 disables
  enum class Blur { None, Gaussian, Bilateral } blur = Blur::Gaussian;
  int blur_size = 5;
  double gaussian_sigma = 0.0;  // 0: OpenCV's rule 0.3·((size − 1)/2 − 1) + 0.8
  double bilateral_sigma_space = 2.0, bilateral_sigma_range = 1.5;
  bool fill_remaining = true;
};

// The paper's kernels, for LiDAR density (KITTI, ~5 % of the pixels in the lower two thirds).
IpBasicOptions ip_basic_lidar_options();
// Larger kernels for VIO density (VOID, ~0.5 %, points clustered at image corners); see ip_basic.cpp.
IpBasicOptions ip_basic_vio_options();

Tensor ip_basic(const Tensor& sparse, const IpBasicOptions& opt);
Tensor ip_basic_lidar(const Tensor& sparse, const Tensor& image, const Tensor& K);
Tensor ip_basic_vio(const Tensor& sparse, const Tensor& image, const Tensor& K);

}  // namespace mondi::teachers
