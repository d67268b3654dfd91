#include "model/teachers/geodesic_fill.h"

#include <algorithm>
#include <cmath>
#include <queue>
#include <stdexcept>
#include <vector>

#include "model/teachers/image_filters.h"
#include "model/teachers/teacher.h"

namespace mondi::teachers {

namespace {

struct Entry {
  double d;
  int32_t src, pix;
  bool operator>(const Entry& o) const {
    if (d != o.d) return d > o.d;
    if (src != o.src) return src > o.src;
    return pix > o.pix;
  }
};

}  // namespace

Tensor geodesic_fill(const Tensor& sparse, const Tensor& image, const GeodesicOptions& opt) {
  const bool has_image = image.defined();
  check_teacher_inputs(sparse, image, Tensor(), "geodesic_fill", false);
  if (opt.k < 1 || opt.k > 16) throw std::invalid_argument("geodesic_fill: k must be in 1..16");
  if (!(opt.colour_weight >= 0) || !(opt.sigma > 0) || !(opt.guide_sigma >= 0))
    throw std::invalid_argument("geodesic_fill: colour_weight and guide_sigma must be >= 0, sigma > 0");
  const int H = int(sparse.dim(0)), W = int(sparse.dim(1));
  const std::size_t n = std::size_t(H) * W;
  const float* z = sparse.data<float>();

  std::vector<float> guide;  // n × 3
  const bool use_colour = has_image && opt.colour_weight > 0;
  if (use_colour) {
    Tensor im = image.to(DType::F32);
    const float* px = im.data<float>();
    guide.resize(n * 3);
    for (int c = 0; c < 3; ++c) {
      Plane ch(H, W);
      for (std::size_t i = 0; i < n; ++i) ch.v[i] = px[i * 3 + c];
      if (opt.guide_sigma > 0) {
        int size = 2 * int(std::ceil(2.5 * opt.guide_sigma)) + 1;
        ch = gaussian_blur(ch, size, opt.guide_sigma);
      }
      for (std::size_t i = 0; i < n; ++i) guide[i * 3 + c] = ch.v[i];
    }
  }
  auto cost = [&](std::size_t p, std::size_t q, double len) {
    if (!use_colour) return len;
    double s = 0;
    for (int c = 0; c < 3; ++c) {
      double d = double(guide[p * 3 + c]) - guide[q * 3 + c];
      s += d * d;
    }
    return len + opt.colour_weight * std::sqrt(s);
  };

  const int K = opt.k;
  std::vector<int32_t> src(n * K, -1);
  std::vector<double> dist(n * K, 0.0);
  std::vector<uint8_t> count(n, 0);
  std::priority_queue<Entry, std::vector<Entry>, std::greater<Entry>> heap;
  for (std::size_t i = 0; i < n; ++i)
    if (z[i] > 0.f) heap.push({0.0, int32_t(i), int32_t(i)});
  static const int dxs[8] = {-1, 0, 1, -1, 1, -1, 0, 1}, dys[8] = {-1, -1, -1, 0, 0, 1, 1, 1};
  const double diag = std::sqrt(2.0);
  auto has_src = [&](std::size_t p, int32_t s) {
    for (int j = 0; j < count[p]; ++j)
      if (src[p * K + j] == s) return true;
    return false;
  };
  while (!heap.empty()) {
    Entry e = heap.top();
    heap.pop();
    std::size_t p = std::size_t(e.pix);
    if (count[p] >= K || has_src(p, e.src)) continue;
    src[p * K + count[p]] = e.src;
    dist[p * K + count[p]] = e.d;
    ++count[p];
    const int y = int(p / W), x = int(p % W);
    for (int k = 0; k < 8; ++k) {
      int yy = y + dys[k], xx = x + dxs[k];
      if (yy < 0 || yy >= H || xx < 0 || xx >= W) continue;
      std::size_t q = std::size_t(yy) * W + xx;
      if (count[q] >= K || has_src(q, e.src)) continue;
      heap.push({e.d + cost(p, q, (dxs[k] != 0 && dys[k] != 0) ? diag : 1.0), e.src, int32_t(q)});
    }
  }

  Tensor out = Tensor::empty({H, W});
  float* o = out.data<float>();
  for (std::size_t p = 0; p < n; ++p) {
    if (z[p] > 0.f) {
      o[p] = z[p];
      continue;
    }
    double num = 0, den = 0, g1 = dist[p * K];
    for (int j = 0; j < count[p]; ++j) {
      double w = std::exp(-(dist[p * K + j] - g1) / opt.sigma);
      num += w * z[src[p * K + j]];
      den += w;
    }
    o[p] = float(num / den);
  }
  return out;
}

Tensor geodesic_fill(const Tensor& sparse, const Tensor& image, const Tensor& K) {
  check_teacher_inputs(sparse, image, K, "geodesic_fill", true);
  return geodesic_fill(sparse, image, GeodesicOptions{});
}

}  // namespace mondi::teachers
