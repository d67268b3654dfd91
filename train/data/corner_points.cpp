#include "train/data/corner_points.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <vector>

namespace mondi::data {

std::vector<double> shi_tomasi_response(const Tensor& image, CornerWindow window) {
  const int64_t H = image.dim(0), W = image.dim(1), N = H * W;
  const std::vector<double> px = image.to_vector();
  const std::size_t n_px = std::size_t(N);
  std::vector<double> grey(n_px), gxx(n_px), gxy(n_px), gyy(n_px);
  for (std::size_t i = 0; i < n_px; ++i) grey[i] = 0.299 * px[3 * i] + 0.587 * px[3 * i + 1] + 0.114 * px[3 * i + 2];
  auto g = [&](int64_t y, int64_t x) {
    return grey[std::size_t(std::clamp<int64_t>(y, 0, H - 1) * W + std::clamp<int64_t>(x, 0, W - 1))];
  };
  for (int64_t y = 0; y < H; ++y)
    for (int64_t x = 0; x < W; ++x) {
      const double gx = 0.5 * (g(y, x + 1) - g(y, x - 1)), gy = 0.5 * (g(y + 1, x) - g(y - 1, x));
      const std::size_t i = std::size_t(y * W + x);
      gxx[i] = gx * gx, gxy[i] = gx * gy, gyy[i] = gy * gy;
    }
  std::vector<double> score(n_px, 0.0);
  const bool box = window == CornerWindow::Box5;
  const int64_t border = box ? 2 : 0;
  for (int64_t y = border; y < H - border; ++y)
    for (int64_t x = border; x < W - border; ++x) {
      static constexpr double kBinomial[5] = {1, 4, 6, 4, 1};
      double a = 0, b = 0, c = 0;
      for (int64_t v = std::max<int64_t>(0, y - 2); v <= std::min<int64_t>(H - 1, y + 2); ++v)
        for (int64_t u = std::max<int64_t>(0, x - 2); u <= std::min<int64_t>(W - 1, x + 2); ++u) {
          const std::size_t j = std::size_t(v * W + u);
          if (box) {
            a += gxx[j], b += gxy[j], c += gyy[j];
          } else {
            const double w = kBinomial[v - y + 2] * kBinomial[u - x + 2] / 256.0;
            a += w * gxx[j], b += w * gxy[j], c += w * gyy[j];
          }
        }
      score[std::size_t(y * W + x)] = 0.5 * (a + c) - std::sqrt(0.25 * (a - c) * (a - c) + b * b);
    }
  return score;
}

std::vector<int64_t> corner_peaks(const std::vector<double>& score, const Tensor& depth, double min_response) {
  const int64_t H = depth.dim(0), W = depth.dim(1);
  const std::vector<double> d = depth.to_vector();
  std::vector<int64_t> peaks;
  for (int64_t y = 0; y < H; ++y)
    for (int64_t x = 0; x < W; ++x) {
      const int64_t i = y * W + x;
      const double s = score[std::size_t(i)];
      if (!(d[std::size_t(i)] > 0) || !(s > min_response)) continue;
      bool is_max = true;
      for (int64_t v = std::max<int64_t>(0, y - 1); is_max && v <= std::min<int64_t>(H - 1, y + 1); ++v)
        for (int64_t u = std::max<int64_t>(0, x - 1); u <= std::min<int64_t>(W - 1, x + 1); ++u) {
          const int64_t j = v * W + u;
          if (j != i && (score[std::size_t(j)] > s || (score[std::size_t(j)] == s && j < i))) is_max = false;
        }
      if (is_max) peaks.push_back(i);
    }
  std::sort(peaks.begin(), peaks.end(), [&](int64_t a, int64_t b) {
    return score[std::size_t(a)] != score[std::size_t(b)] ? score[std::size_t(a)] > score[std::size_t(b)] : a < b;
  });
  return peaks;
}

std::vector<int64_t> take_spaced(const std::vector<int64_t>& candidates, int64_t H, int64_t W, int min_distance,
                                 int64_t max_n) {
  // An occupancy grid of cell size min_distance: only the 3×3 neighbouring cells can be too close.
  const int64_t cell = std::max(1, min_distance), md2 = int64_t(min_distance) * min_distance;
  const int64_t GH = (H + cell - 1) / cell, GW = (W + cell - 1) / cell;
  std::vector<std::vector<int64_t>> grid(std::size_t(GH * GW));
  std::vector<int64_t> kept;
  for (std::size_t k = 0; k < candidates.size() && int64_t(kept.size()) < max_n; ++k) {
    const int64_t i = candidates[k], y = i / W, x = i % W, cy = y / cell, cx = x / cell;
    bool free = true;
    for (int64_t v = std::max<int64_t>(0, cy - 1); free && v <= std::min(GH - 1, cy + 1); ++v)
      for (int64_t u = std::max<int64_t>(0, cx - 1); free && u <= std::min(GW - 1, cx + 1); ++u)
        for (int64_t j : grid[std::size_t(v * GW + u)]) {
          const int64_t dy = j / W - y, dx = j % W - x;
          if (dy * dy + dx * dx < md2) {
            free = false;
            break;
          }
        }
    if (!free) continue;
    grid[std::size_t(cy * GW + cx)].push_back(i);
    kept.push_back(i);
  }
  return kept;
}

Tensor samplable_depth(const Tensor& depth, double max_depth) {
  Tensor z = depth.to(DType::F32).clone();
  float* d = z.data<float>();
  for (int64_t i = 0; i < z.numel(); ++i)
    if (!(d[i] > 0) || !std::isfinite(d[i]) || (max_depth > 0 && d[i] > max_depth)) d[i] = 0;
  return z;
}

std::vector<int64_t> corner_point_order(const Tensor& image, const Tensor& depth, const CornerOptions& o,
                                        int64_t max_n) {
  if (image.rank() != 3 || image.dim(2) != 3 || depth.rank() != 2 || image.dim(0) != depth.dim(0) ||
      image.dim(1) != depth.dim(1))
    throw std::invalid_argument("corner sampler: expected image [H][W][3] and depth [H][W], got " +
                                shape_str(image.shape()) + " and " + shape_str(depth.shape()));
  if (o.n_points < 0 || o.min_distance < 0 || max_n < 0 || !(o.max_depth >= 0))
    throw std::invalid_argument("corner sampler: negative n_points, min_distance, count or max_depth");
  const int64_t H = image.dim(0), W = image.dim(1), N = H * W;
  const Tensor z = samplable_depth(depth, o.max_depth);
  const float* d = z.data<float>();
  int64_t n_valid = 0;
  for (int64_t i = 0; i < N; ++i) n_valid += d[i] > 0;
  const std::vector<double> score = shi_tomasi_response(image.to(DType::F32), o.window);
  // Box5 has no response at the border; only a positive response counts as a corner there.
  const std::vector<int64_t> corners = corner_peaks(score, z, o.window == CornerWindow::Box5 ? 1e-9 : 0.0);
  const int64_t want = std::min<int64_t>(max_n, n_valid);
  std::vector<int64_t> order = take_spaced(corners, H, W, o.min_distance, want);
  if (!o.top_up || int64_t(order.size()) >= want) return order;
  std::vector<char> used(std::size_t(N), 0), is_corner(std::size_t(N), 0);
  for (int64_t i : order) used[std::size_t(i)] = 1;
  for (int64_t i : corners) is_corner[std::size_t(i)] = 1;
  for (int64_t i : corners)
    if (!used[std::size_t(i)]) order.push_back(i);
  std::vector<int64_t> rest;
  for (int64_t i = 0; i < N; ++i)
    if (d[i] > 0 && !is_corner[std::size_t(i)]) rest.push_back(i);
  std::sort(rest.begin(), rest.end(), [&](int64_t a, int64_t b) {
    return score[std::size_t(a)] != score[std::size_t(b)] ? score[std::size_t(a)] > score[std::size_t(b)] : a < b;
  });
  order.insert(order.end(), rest.begin(), rest.end());
  order.resize(std::size_t(want));
  return order;
}

Tensor corner_sparse_depth(const Tensor& image, const Tensor& depth, const CornerOptions& o) {
  const std::vector<int64_t> order = corner_point_order(image, depth, o, o.n_points);
  Tensor z = depth.to(DType::F32);
  Tensor out = Tensor::zeros({image.dim(0), image.dim(1)});
  float* dst = out.data<float>();
  for (int64_t i : order) dst[i] = z.data<float>()[i];
  return out;
}

}  // namespace mondi::data
