#include "engine/colormap.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace mondi {

namespace {
struct Anchor {
  double t, r, g, b;
};
constexpr Anchor kAnchors[] = {
    {0.00, 48, 18, 59},    {0.10, 68, 84, 196},  {0.20, 62, 145, 250}, {0.30, 30, 204, 222},
    {0.42, 70, 246, 130},  {0.55, 170, 250, 55}, {0.66, 238, 206, 45}, {0.77, 251, 136, 28},
    {0.88, 214, 56, 8},    {1.00, 122, 4, 3},
};
uint8_t to_u8(double v) { return uint8_t(std::clamp(std::lround(v), 0l, 255l)); }
}  // namespace

Rgb8 colormap_turbo(double t) {
  if (std::isnan(t)) return {0, 0, 0};
  t = std::clamp(t, 0.0, 1.0);
  int k = 0;
  while (k < 8 && t > kAnchors[k + 1].t) ++k;
  const Anchor &a = kAnchors[k], &b = kAnchors[k + 1];
  const double u = (t - a.t) / (b.t - a.t);
  return {to_u8(a.r + u * (b.r - a.r)), to_u8(a.g + u * (b.g - a.g)), to_u8(a.b + u * (b.b - a.b))};
}

Image8 colorize(const Tensor& map_hw, double lo, double hi, const Tensor* mask, bool invert) {
  if (!map_hw.defined() || map_hw.rank() != 2) throw std::invalid_argument("colorize: expected a [H][W] map");
  if (!(lo < hi) || !std::isfinite(lo) || !std::isfinite(hi))
    throw std::invalid_argument("colorize: the range needs lo < hi (got " + std::to_string(lo) + ", " +
                                std::to_string(hi) + ")");
  if (mask && mask->shape() != map_hw.shape())
    throw std::invalid_argument("colorize: mask " + shape_str(mask->shape()) + " differs from map " +
                                shape_str(map_hw.shape()));
  const std::vector<double> v = map_hw.to_vector();
  std::vector<double> m;
  if (mask) m = mask->to_vector();
  Image8 img;
  img.H = int(map_hw.dim(0));
  img.W = int(map_hw.dim(1));
  img.C = 3;
  img.px.assign(v.size() * 3, 0);
  for (std::size_t i = 0; i < v.size(); ++i) {
    if ((mask && m[i] == 0) || !std::isfinite(v[i])) continue;
    double t = (v[i] - lo) / (hi - lo);
    Rgb8 c = colormap_turbo(invert ? 1.0 - t : t);
    img.px[3 * i] = c.r;
    img.px[3 * i + 1] = c.g;
    img.px[3 * i + 2] = c.b;
  }
  return img;
}

}  // namespace mondi
