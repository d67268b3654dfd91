#pragma once
// VIO-like sparse depth for RGB-D captures: the depth at image corners, as a visual-inertial tracker
// would keep them. Corner score = Shi–Tomasi λ_min of the structure tensor
//   M = Σ_{5×5 window} w [gx², gx·gy; gx·gy, gy²] = [a b; b c],  λ_min = (a+c)/2 − sqrt(((a−c)/2)² + b²),
// w = binomial (1 4 6 4 1)ᵀ(1 4 6 4 1)/256 (a Gaussian-like window keeps maxima centred on corners),
// with central-difference gradients of the grey image 0.299R + 0.587G + 0.114B. Candidates are 3×3
// local maxima with λ_min > 0 and valid depth, taken greedily by decreasing score (ties: lower pixel
// index) at least `min_distance` px apart; if that leaves fewer than n points, the remaining
// candidates (then any valid pixels, by score) fill up to n. Deterministic. The variants (unweighted
// window, no top-up) and a depth cap are options of the one sampler below.
#include <cstdint>
#include <vector>

#include "engine/tensor.h"

namespace mondi::data {

// The building blocks.
// Shi–Tomasi λ_min per pixel of image [H][W][3] (0..255). Binomial5: the weighted window above, clipped
// at the border; Box5: the unweighted 5×5 sum, 0 within 2 px of the border.
enum class CornerWindow { Binomial5, Box5 };
std::vector<double> shi_tomasi_response(const Tensor& image, CornerWindow window);
// Pixels with depth > 0 whose response exceeds min_response and is the maximum of their (clipped) 3×3
// neighbourhood (ties: the lower pixel index wins), by decreasing response (ties: lower index first).
std::vector<int64_t> corner_peaks(const std::vector<double>& response, const Tensor& depth, double min_response);
// Greedily keeps candidates in the given order that lie at least min_distance px (Euclidean) from every
// kept one, up to max_n; returns the kept ones in order.
std::vector<int64_t> take_spaced(const std::vector<int64_t>& candidates, int64_t H, int64_t W, int min_distance,
                                 int64_t max_n);

// The one corner sampler of the project (import-rgbd, simulate-sparse --pattern corners, the tests).
struct CornerOptions {
  int n_points = 0;
  int min_distance = 4;                           // px between kept corners (Euclidean)
  CornerWindow window = CornerWindow::Binomial5;  // Box5: the unweighted 5×5 window, no response at the border
  bool top_up = true;                             // fill up to n_points when the image has too few spaced corners
  double max_depth = 8.0;  // m; pixels beyond it are never sampled (0 = no cap): the VOID student predicts ≤ 8 m
                           // and an RGB-D camera's far returns are mostly flying pixels
};

// depth with 0 wherever it is not a positive finite value ≤ max_depth (max_depth 0: no cap): the pixels a
// sampler may take. Shared by every sparse pattern so they all obey one --max_point_depth.
Tensor samplable_depth(const Tensor& depth, double max_depth);

// The sampler's ranking: spaced corners in the greedy order, then (top_up) the unused corners and the
// other valid pixels by decreasing response; at most `max_n` entries. Selecting k points keeps the first
// k of it, so the selection for k is a subset of the selection for any larger count (nested subsets).
std::vector<int64_t> corner_point_order(const Tensor& image, const Tensor& depth, const CornerOptions& options,
                                        int64_t max_n);

// image [H][W][3] 0..255, depth [H][W] metres; returns [H][W] holding the depth at the first
// options.n_points pixels of corner_point_order (with top_up that is min(n_points, #valid pixels within
// max_depth) of them) and 0 elsewhere.
Tensor corner_sparse_depth(const Tensor& image, const Tensor& depth, const CornerOptions& options);

}  // namespace mondi::data
