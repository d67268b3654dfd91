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

  // Per pixel: up to K accepted (final) sources and up to K tentative ones (upper bounds). A candidate
  // (d, s) is dropped when K accepted-or-tentative entries at the pixel precede it in (distance, source)
  // order: those K sources reach the pixel no later, so s cannot be among its k nearest.
  const int K = opt.k;
  std::vector<int32_t> src(n * K, -1), tsrc(n * K, -1);
  std::vector<double> dist(n * K, 0.0), tdist(n * K, 0.0);
  std::vector<uint8_t> count(n, 0), tcount(n, 0);
  std::priority_queue<Entry, std::vector<Entry>, std::greater<Entry>> heap;
  auto before = [](double d1, int32_t s1, double d2, int32_t s2) { return d1 < d2 || (d1 == d2 && s1 < s2); };
  auto has_src = [&](std::size_t p, int32_t s) {
    for (int j = 0; j < count[p]; ++j)
      if (src[p * K + j] == s) return true;
    return false;
  };
  auto relax = [&](std::size_t q, int32_t s, double d) {
    if (count[q] >= K || has_src(q, s)) return;
    double* td = &tdist[q * K];
    int32_t* ts = &tsrc[q * K];
    const int tn = tcount[q];
    int better = count[q], worst = -1;
    for (int j = 0; j < tn; ++j) {
      if (ts[j] == s) {
        if (d < td[j]) {
          td[j] = d;
          heap.push({d, s, int32_t(q)});
        }
        return;
      }
      if (before(td[j], ts[j], d, s)) ++better;
      if (worst < 0 || before(td[worst], ts[worst], td[j], ts[j])) worst = j;
    }
    if (better >= K) return;
    if (tn < K) {
      td[tn] = d;
      ts[tn] = s;
      ++tcount[q];
    } else {
      td[worst] = d;
      ts[worst] = s;
    }
    heap.push({d, s, int32_t(q)});
  };
  for (std::size_t i = 0; i < n; ++i)
    if (z[i] > 0.f) relax(i, int32_t(i), 0.0);
  static const int dxs[8] = {-1, 0, 1, -1, 1, -1, 0, 1}, dys[8] = {-1, -1, -1, 0, 0, 1, 1, 1};
  const double diag = std::sqrt(2.0);
  while (!heap.empty()) {
    const Entry e = heap.top();
    heap.pop();
    const std::size_t p = std::size_t(e.pix);
    int slot = -1;
    for (int j = 0; j < tcount[p]; ++j)
      if (tsrc[p * K + j] == e.src) slot = j;
    if (slot < 0 || tdist[p * K + slot] != e.d || count[p] >= K) continue;  // stale or dominated
    const int last = tcount[p] - 1;
    tsrc[p * K + slot] = tsrc[p * K + last];
    tdist[p * K + slot] = tdist[p * K + last];
    --tcount[p];
    src[p * K + count[p]] = e.src;
    dist[p * K + count[p]] = e.d;
    ++count[p];
    const int y = int(p / W), x = int(p % W);
    for (int k = 0; k < 8; ++k) {
      const int yy = y + dys[k], xx = x + dxs[k];
      if (yy < 0 || yy >= H || xx < 0 || xx >= W) continue;
      const std::size_t q = std::size_t(yy) * W + xx;
      relax(q, e.src, e.d + cost(p, q, (dxs[k] != 0 && dys[k] != 0) ? diag : 1.0));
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
