#include "train/eval/simulate_sparse.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <stdexcept>
#include <string>
#include <vector>

#include "engine/rng.h"
#include "train/data/corner_points.h"

namespace mondi::eval {

namespace {
void check_depth(const Tensor& depth, const char* what) {
  if (!depth.defined() || depth.rank() != 2)
    throw std::invalid_argument(std::string(what) + ": depth must be a [H][W] map");
}
}  // namespace

Tensor simulate_corner_sparse(const Tensor& image, const Tensor& depth, int n_points, int min_distance) {
  check_depth(depth, "simulate_corner_sparse");
  const int H = int(depth.dim(0)), W = int(depth.dim(1));
  if (!image.defined() || image.rank() != 3 || image.dim(0) != H || image.dim(1) != W || image.dim(2) != 3)
    throw std::invalid_argument("simulate_corner_sparse: image must be [H][W][3] like the depth");
  if (n_points < 1 || min_distance < 1)
    throw std::invalid_argument("simulate_corner_sparse: n_points and min_distance must be >= 1");
  const std::vector<double> resp = data::shi_tomasi_response(image, data::CornerWindow::Box5);
  const std::vector<int64_t> peaks = data::corner_peaks(resp, depth, 1e-9);
  const std::vector<double> d = depth.to_vector();
  Tensor out = Tensor::zeros({H, W});
  float* o = out.data<float>();
  for (int64_t i : data::take_spaced(peaks, H, W, min_distance, n_points)) o[i] = float(d[std::size_t(i)]);
  return out;
}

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
