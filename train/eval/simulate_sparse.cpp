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

Tensor simulate_corner_sparse(const Tensor& image, const Tensor& depth, int n_points, int min_distance) {
  check_depth(depth, "simulate_corner_sparse");
  const int H = int(depth.dim(0)), W = int(depth.dim(1));
  if (!image.defined() || image.rank() != 3 || image.dim(0) != H || image.dim(1) != W || image.dim(2) != 3)
    throw std::invalid_argument("simulate_corner_sparse: image must be [H][W][3] like the depth");
  if (n_points < 1 || min_distance < 1)
    throw std::invalid_argument("simulate_corner_sparse: n_points and min_distance must be >= 1");
  const std::vector<double> px = image.to_vector(), d = depth.to_vector();
  const std::size_t n = std::size_t(H) * W;
  std::vector<double> grey(n), ixx(n, 0), iyy(n, 0), ixy(n, 0), resp(n, 0);
  for (std::size_t i = 0; i < n; ++i) grey[i] = 0.299 * px[3 * i] + 0.587 * px[3 * i + 1] + 0.114 * px[3 * i + 2];
  auto G = [&](int y, int x) { return grey[std::size_t(std::clamp(y, 0, H - 1)) * W + std::clamp(x, 0, W - 1)]; };
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      double gx = 0.5 * (G(y, x + 1) - G(y, x - 1)), gy = 0.5 * (G(y + 1, x) - G(y - 1, x));
      std::size_t i = std::size_t(y) * W + x;
      ixx[i] = gx * gx;
      iyy[i] = gy * gy;
      ixy[i] = gx * gy;
    }
  for (int y = 2; y < H - 2; ++y)
    for (int x = 2; x < W - 2; ++x) {
      double a = 0, b = 0, c = 0;
      for (int dy = -2; dy <= 2; ++dy)
        for (int dx = -2; dx <= 2; ++dx) {
          std::size_t j = std::size_t(y + dy) * W + x + dx;
          a += ixx[j];
          b += ixy[j];
          c += iyy[j];
        }
      resp[std::size_t(y) * W + x] = 0.5 * (a + c) - std::sqrt(0.25 * (a - c) * (a - c) + b * b);
    }
  std::vector<int> cand;
  for (int y = 1; y < H - 1; ++y)
    for (int x = 1; x < W - 1; ++x) {
      std::size_t i = std::size_t(y) * W + x;
      if (!(resp[i] > 1e-9) || !(d[i] > 0)) continue;
      bool peak = true;
      for (int dy = -1; dy <= 1 && peak; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          std::size_t j = std::size_t(y + dy) * W + x + dx;
          if (j == i) continue;
          if (resp[j] > resp[i] || (resp[j] == resp[i] && j < i)) {
            peak = false;
            break;
          }
        }
      if (peak) cand.push_back(int(i));
    }
  std::sort(cand.begin(), cand.end(), [&](int a, int b) { return resp[a] != resp[b] ? resp[a] > resp[b] : a < b; });
  Tensor out = Tensor::zeros({H, W});
  float* o = out.data<float>();
  std::vector<int> taken_y, taken_x;
  const int cell = min_distance;
  const int gh = (H + cell - 1) / cell, gw = (W + cell - 1) / cell;
  std::vector<std::vector<int>> grid(std::size_t(gh) * gw);
  int count = 0;
  for (int i : cand) {
    if (count >= n_points) break;
    int y = i / W, x = i % W, cy = y / cell, cx = x / cell;
    bool ok = true;
    for (int gy = std::max(0, cy - 1); gy <= std::min(gh - 1, cy + 1) && ok; ++gy)
      for (int gx = std::max(0, cx - 1); gx <= std::min(gw - 1, cx + 1) && ok; ++gx)
        for (int j : grid[std::size_t(gy) * gw + gx]) {
          int yy = j / W, xx = j % W;
          if ((yy - y) * (yy - y) + (xx - x) * (xx - x) < min_distance * min_distance) {
            ok = false;
            break;
          }
        }
    if (!ok) continue;
    grid[std::size_t(cy) * gw + cx].push_back(i);
    o[i] = float(d[i]);
    ++count;
  }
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
