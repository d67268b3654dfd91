#include "train/data/corner_points.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <stdexcept>
#include <vector>

namespace mondi::data {

Tensor corner_sparse_depth(const Tensor& image, const Tensor& depth, int n_points, int min_distance) {
  if (image.rank() != 3 || image.dim(2) != 3 || depth.rank() != 2 || image.dim(0) != depth.dim(0) ||
      image.dim(1) != depth.dim(1))
    throw std::invalid_argument("corner_sparse_depth: expected image [H][W][3] and depth [H][W], got " +
                                shape_str(image.shape()) + " and " + shape_str(depth.shape()));
  if (n_points < 0 || min_distance < 0) throw std::invalid_argument("corner_sparse_depth: negative n_points/min_distance");
  const int64_t H = image.dim(0), W = image.dim(1), N = H * W;
  Tensor im = image.to(DType::F32), z = depth.to(DType::F32);
  const float* px = im.data<float>();
  const float* d = z.data<float>();

  const std::size_t n_px = static_cast<std::size_t>(N);
  std::vector<double> grey(n_px), gxx(n_px), gxy(n_px), gyy(n_px);
  for (int64_t i = 0; i < N; ++i) grey[std::size_t(i)] = 0.299 * px[3 * i] + 0.587 * px[3 * i + 1] + 0.114 * px[3 * i + 2];
  auto g = [&](int64_t y, int64_t x) { return grey[std::size_t(std::clamp<int64_t>(y, 0, H - 1) * W + std::clamp<int64_t>(x, 0, W - 1))]; };
  for (int64_t y = 0; y < H; ++y)
    for (int64_t x = 0; x < W; ++x) {
      const double gx = 0.5 * (g(y, x + 1) - g(y, x - 1)), gy = 0.5 * (g(y + 1, x) - g(y - 1, x));
      const std::size_t i = std::size_t(y * W + x);
      gxx[i] = gx * gx, gxy[i] = gx * gy, gyy[i] = gy * gy;
    }
  std::vector<double> score(n_px, 0.0);
  for (int64_t y = 0; y < H; ++y)
    for (int64_t x = 0; x < W; ++x) {
      static constexpr double kBinomial[5] = {1, 4, 6, 4, 1};
      double a = 0, b = 0, c = 0;
      for (int64_t v = std::max<int64_t>(0, y - 2); v <= std::min<int64_t>(H - 1, y + 2); ++v)
        for (int64_t u = std::max<int64_t>(0, x - 2); u <= std::min<int64_t>(W - 1, x + 2); ++u) {
          const std::size_t j = std::size_t(v * W + u);
          const double w = kBinomial[v - y + 2] * kBinomial[u - x + 2] / 256.0;
          a += w * gxx[j], b += w * gxy[j], c += w * gyy[j];
        }
      score[std::size_t(y * W + x)] = 0.5 * (a + c) - std::sqrt(0.25 * (a - c) * (a - c) + b * b);
    }

  std::vector<int64_t> corners, rest;
  for (int64_t y = 0; y < H; ++y)
    for (int64_t x = 0; x < W; ++x) {
      const int64_t i = y * W + x;
      if (!(d[i] > 0)) continue;
      const double s = score[std::size_t(i)];
      bool is_max = s > 0;
      for (int64_t v = std::max<int64_t>(0, y - 1); is_max && v <= std::min<int64_t>(H - 1, y + 1); ++v)
        for (int64_t u = std::max<int64_t>(0, x - 1); u <= std::min<int64_t>(W - 1, x + 1); ++u) {
          const int64_t j = v * W + u;
          if (j != i && (score[std::size_t(j)] > s || (score[std::size_t(j)] == s && j < i))) is_max = false;
        }
      (is_max ? corners : rest).push_back(i);
    }
  auto by_score = [&](int64_t a, int64_t b) {
    return score[std::size_t(a)] != score[std::size_t(b)] ? score[std::size_t(a)] > score[std::size_t(b)] : a < b;
  };
  std::sort(corners.begin(), corners.end(), by_score);

  Tensor out = Tensor::zeros({H, W});
  float* o = out.data<float>();
  const int64_t want = std::min<int64_t>(n_points, int64_t(corners.size() + rest.size()));
  int64_t taken = 0;
  std::vector<char> used_corner(corners.size(), 0);
  // Greedy spacing through an occupancy grid of cell size min_distance.
  const int64_t cell = std::max(1, min_distance);
  const int64_t GH = (H + cell - 1) / cell, GW = (W + cell - 1) / cell;
  std::vector<std::vector<int64_t>> grid(static_cast<std::size_t>(GH * GW));
  for (std::size_t k = 0; k < corners.size() && taken < want; ++k) {
    const int64_t i = corners[k], y = i / W, x = i % W, cy = y / cell, cx = x / cell;
    bool free = true;
    for (int64_t v = std::max<int64_t>(0, cy - 1); free && v <= std::min(GH - 1, cy + 1); ++v)
      for (int64_t u = std::max<int64_t>(0, cx - 1); free && u <= std::min(GW - 1, cx + 1); ++u)
        for (int64_t j : grid[std::size_t(v * GW + u)]) {
          const int64_t dy = j / W - y, dx = j % W - x;
          if (dy * dy + dx * dx < int64_t(min_distance) * min_distance) {
            free = false;
            break;
          }
        }
    if (!free) continue;
    grid[std::size_t(cy * GW + cx)].push_back(i);
    o[i] = d[i];
    used_corner[k] = 1;
    ++taken;
  }
  if (taken < want) {  // top up: unused corners first, then any valid pixel, by score
    std::vector<int64_t> fill;
    for (std::size_t k = 0; k < corners.size(); ++k)
      if (!used_corner[k]) fill.push_back(corners[k]);
    std::sort(rest.begin(), rest.end(), by_score);
    fill.insert(fill.end(), rest.begin(), rest.end());
    for (std::size_t k = 0; k < fill.size() && taken < want; ++k) o[fill[k]] = d[fill[k]], ++taken;
  }
  return out;
}

}  // namespace mondi::data
