#pragma once
// Nearest-neighbour (Voronoi) fill: every pixel takes the depth of the sparse point nearest in
// Euclidean pixel distance, d(p) = z(argmin_{q: z(q) > 0} |p - q|²).
// Computed exactly with the two-pass squared Euclidean distance transform of Felzenszwalb and
// Huttenlocher (column pass, then lower envelope of parabolas per row), carrying the label of the
// nearest point, in integer arithmetic. Ties (several points at the same distance) are resolved by
// a fixed rule: the column pass keeps the upper point (smaller y), the row pass keeps the parabola
// of the larger column at an exact intersection. The result does not depend on the thread count.
#include <cstdint>
#include <vector>

#include "engine/tensor.h"

namespace mondi::teachers {

// Squared distance and flat index (y*W + x) of the nearest point for every pixel. `valid` is a
// row-major H*W mask with at least one non-zero entry.
struct NearestLabels {
  std::vector<int64_t> dist2;
  std::vector<int32_t> label;
};
NearestLabels nearest_labels(const std::vector<uint8_t>& valid, int H, int W);

Tensor nearest_fill(const Tensor& sparse, const Tensor& image, const Tensor& K);

}  // namespace mondi::teachers
