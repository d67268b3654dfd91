#pragma once
// Image-guided edge-aware interpolation by geodesic distance on the colour image.
// The image (Gaussian-smoothed, σ = guide_sigma, per channel) defines an 8-neighbour graph with
// edge cost  c(p, q) = |p − q| + γ·‖I(p) − I(q)‖₂  (pixels; colour in 0..255), so crossing a colour
// edge is expensive. For every pixel p the k sparse points s_1..s_k with the smallest geodesic
// distances g_1 <= … <= g_k (shortest-path costs) are found exactly by a multi-source Dijkstra that
// keeps k distinct sources per pixel, and
//   d(p) = Σ_j w_j z(s_j) / Σ_j w_j,   w_j = exp(−(g_j − g_1)/σ);
// at the sparse points d = z. Heap order is (distance, source index, pixel index), a strict total
// order, so the result is deterministic. Without an image (or with γ = 0) this is a soft Voronoi
// fill on the 8-neighbour chamfer distance.
#include "engine/tensor.h"

namespace mondi::teachers {

struct GeodesicOptions {
  int k = 4;                   // sources blended per pixel
  double colour_weight = 0.25; // γ: cost per unit of RGB distance
  double sigma = 4.0;          // softness of the blend, in cost units (≈ pixels)
  double guide_sigma = 1.0;    // pre-smoothing of the guide image (0 = none)
};

Tensor geodesic_fill(const Tensor& sparse, const Tensor& image, const GeodesicOptions& opt);
Tensor geodesic_fill(const Tensor& sparse, const Tensor& image, const Tensor& K);

}  // namespace mondi::teachers
