#include "train/eval/simulate_sparse.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <stdexcept>
#include <string>
#include <vector>

#include "engine/rng.h"

namespace mondi::eval {

namespace {
void check_depth(const Tensor& depth, const char* what) {
  if (!depth.defined() || depth.rank() != 2)
    throw std::invalid_argument(std::string(what) + ": depth must be a [H][W] map");
}
}  // namespace

Tensor simulate_lidar_sparse(const Tensor& depth, int n_lines, double top_fraction, double keep, uint64_t seed) {
  check_depth(depth, "simulate_lidar_sparse");
  if (n_lines < 1 || !(top_fraction >= 0 && top_fraction < 1) || !(keep > 0 && keep <= 1))
    throw std::invalid_argument("simulate_lidar_sparse: need n_lines >= 1, 0 <= top_fraction < 1, 0 < keep <= 1");
  const int H = int(depth.dim(0)), W = int(depth.dim(1));
  const std::vector<double> d = depth.to_vector();
  Rng rng(seed, stream_id("lidar_sparse"));
  Tensor out = Tensor::zeros({H, W});
  float* o = out.data<float>();
  const double y0 = top_fraction * H, step = (H - y0) / n_lines;
  for (int l = 0; l < n_lines; ++l) {
    int y = std::min(H - 1, int(std::floor(y0 + (l + 0.5) * step)));
    for (int x = 0; x < W; ++x) {
      std::size_t i = std::size_t(y) * W + x;
      if (d[i] > 0 && rng.uniform(i) < keep) o[i] = float(d[i]);
    }
  }
  return out;
}

Tensor simulate_uniform_sparse(const Tensor& depth, int n_points, uint64_t seed) {
  check_depth(depth, "simulate_uniform_sparse");
  if (n_points < 1) throw std::invalid_argument("simulate_uniform_sparse: n_points must be >= 1");
  const int H = int(depth.dim(0)), W = int(depth.dim(1));
  const std::vector<double> d = depth.to_vector();
  std::vector<int> valid;
  for (std::size_t i = 0; i < d.size(); ++i)
    if (d[i] > 0) valid.push_back(int(i));
  Rng rng(seed, stream_id("uniform_sparse"));
  Tensor out = Tensor::zeros({H, W});
  float* o = out.data<float>();
  const std::size_t m = std::min<std::size_t>(valid.size(), std::size_t(n_points));
  for (std::size_t k = 0; k < m; ++k) {
    std::size_t j = k + std::size_t(rng.below(k, valid.size() - k));
    std::swap(valid[k], valid[j]);
    o[valid[k]] = float(d[valid[k]]);
  }
  return out;
}

}  // namespace mondi::eval
