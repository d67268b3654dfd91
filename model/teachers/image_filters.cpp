#include "model/teachers/image_filters.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

namespace mondi::teachers {

namespace {

void check_odd(int size, const char* what) {
  if (size < 1 || size % 2 == 0)
    throw std::invalid_argument(std::string(what) + ": kernel size must be odd and positive, got " +
                                std::to_string(size));
}

int reflect101(int i, int n) {
  if (n == 1) return 0;
  while (i < 0 || i >= n) {
    if (i < 0) i = -i;
    if (i >= n) i = 2 * (n - 1) - i;
  }
  return i;
}

// Separable running extreme of a size×size window, ignoring pixels outside the image.
template <class Pick>
Plane square_extreme(const Plane& a, int size, float identity, Pick pick) {
  const int r = size / 2, H = a.H, W = a.W;
  Plane tmp(H, W), out(H, W);
#pragma omp parallel for schedule(static)
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      float m = identity;
      for (int xx = std::max(0, x - r); xx <= std::min(W - 1, x + r); ++xx) m = pick(m, a.at(y, xx));
      tmp.at(y, x) = m;
    }
#pragma omp parallel for schedule(static)
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      float m = identity;
      for (int yy = std::max(0, y - r); yy <= std::min(H - 1, y + r); ++yy) m = pick(m, tmp.at(yy, x));
      out.at(y, x) = m;
    }
  return out;
}

}  // namespace

Plane dilate_diamond(const Plane& a, int radius) {
  if (radius < 0) throw std::invalid_argument("dilate_diamond: negative radius");
  const int H = a.H, W = a.W;
  Plane out(H, W);
#pragma omp parallel for schedule(static)
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      float m = -std::numeric_limits<float>::infinity();
      for (int dy = -radius; dy <= radius; ++dy) {
        int yy = y + dy;
        if (yy < 0 || yy >= H) continue;
        int rx = radius - std::abs(dy);
        for (int xx = std::max(0, x - rx); xx <= std::min(W - 1, x + rx); ++xx) m = std::max(m, a.at(yy, xx));
      }
      out.at(y, x) = m;
    }
  return out;
}

Plane dilate_square(const Plane& a, int size) {
  check_odd(size, "dilate_square");
  return square_extreme(a, size, -std::numeric_limits<float>::infinity(),
                        [](float m, float v) { return std::max(m, v); });
}

Plane erode_square(const Plane& a, int size) {
  check_odd(size, "erode_square");
  return square_extreme(a, size, std::numeric_limits<float>::infinity(),
                        [](float m, float v) { return std::min(m, v); });
}

Plane median_filter(const Plane& a, int size) {
  check_odd(size, "median_filter");
  const int r = size / 2, H = a.H, W = a.W;
  Plane out(H, W);
#pragma omp parallel
  {
    std::vector<float> win(std::size_t(size) * size);
#pragma omp for schedule(static)
    for (int y = 0; y < H; ++y)
      for (int x = 0; x < W; ++x) {
        std::size_t n = 0;
        for (int dy = -r; dy <= r; ++dy)
          for (int dx = -r; dx <= r; ++dx)
            win[n++] = a.at(std::clamp(y + dy, 0, H - 1), std::clamp(x + dx, 0, W - 1));
        std::nth_element(win.begin(), win.begin() + n / 2, win.begin() + n);
        out.at(y, x) = win[n / 2];
      }
  }
  return out;
}

Plane gaussian_blur(const Plane& a, int size, double sigma) {
  check_odd(size, "gaussian_blur");
  const int r = size / 2, H = a.H, W = a.W;
  if (sigma <= 0) sigma = 0.3 * ((size - 1) * 0.5 - 1) + 0.8;
  std::vector<double> k(size);
  double s = 0;
  for (int i = -r; i <= r; ++i) s += (k[i + r] = std::exp(-double(i * i) / (2 * sigma * sigma)));
  for (double& v : k) v /= s;
  Plane tmp(H, W), out(H, W);
#pragma omp parallel for schedule(static)
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      double acc = 0;
      for (int i = -r; i <= r; ++i) acc += k[i + r] * a.at(y, reflect101(x + i, W));
      tmp.at(y, x) = float(acc);
    }
#pragma omp parallel for schedule(static)
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      double acc = 0;
      for (int i = -r; i <= r; ++i) acc += k[i + r] * tmp.at(reflect101(y + i, H), x);
      out.at(y, x) = float(acc);
    }
  return out;
}

Plane bilateral_filter(const Plane& a, int size, double sigma_space, double sigma_range) {
  check_odd(size, "bilateral_filter");
  if (!(sigma_space > 0) || !(sigma_range > 0))
    throw std::invalid_argument("bilateral_filter: sigmas must be positive");
  const int r = size / 2, H = a.H, W = a.W;
  Plane out(H, W);
#pragma omp parallel for schedule(static)
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      const double c = a.at(y, x);
      double num = 0, den = 0;
      for (int dy = -r; dy <= r; ++dy)
        for (int dx = -r; dx <= r; ++dx) {
          if (dx * dx + dy * dy > r * r) continue;
          double v = a.at(reflect101(y + dy, H), reflect101(x + dx, W));
          double w = std::exp(-double(dx * dx + dy * dy) / (2 * sigma_space * sigma_space) -
                              (v - c) * (v - c) / (2 * sigma_range * sigma_range));
          num += w * v;
          den += w;
        }
      out.at(y, x) = float(num / den);
    }
  return out;
}

}  // namespace mondi::teachers
