#include "train/synth/render.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace mondi::synth {

void camera_ray(const View& view, double u, double v, Vec3* origin, Vec3* direction) {
  Vec3 dc{(u - view.K.cx) / view.K.fx, (v - view.K.cy) / view.K.fy, 1.0};
  *origin = view.camera_to_world.t;
  *direction = view.camera_to_world.R * dc;
}

Frame render(const Scene& scene, const View& view, const RenderOptions& options) {
  if (view.height <= 0 || view.width <= 0)
    throw std::invalid_argument("synth render: bad image size " + std::to_string(view.height) + "x" +
                                std::to_string(view.width));
  static constexpr double kSub[4][2] = {{0.125, 0.375}, {0.375, -0.125}, {-0.125, -0.375}, {-0.375, 0.125}};
  const int H = view.height, W = view.width;
  const double inv_gamma = 1.0 / options.gamma;
  auto tone = [&](double x) {
    return uint8_t(std::floor(255.0 * std::pow(std::clamp(options.exposure * x, 0.0, 1.0), inv_gamma) + 0.5));
  };
  Frame f;
  f.height = H;
  f.width = W;
  f.rgb.assign(size_t(H) * W * 3, 0);
  f.depth.assign(size_t(H) * W, 0.0f);
  std::vector<Vec3> centre(size_t(H) * W);
  std::vector<uint8_t> centre8(size_t(H) * W * 3);
#pragma omp parallel for schedule(dynamic, 4)
  for (int v = 0; v < H; ++v) {
    for (int u = 0; u < W; ++u) {
      Vec3 o, d;
      camera_ray(view, u, v, &o, &d);
      Hit hit;
      size_t i = size_t(v) * W + u;
      centre[i] = scene.radiance(o, d, &hit);
      double z = hit.t;
      if (options.max_depth > 0 && z > options.max_depth) z = 0;
      f.depth[i] = float(z);
      for (int c = 0; c < 3; ++c) centre8[3 * i + c] = tone(centre[i][c]);
    }
  }
  // Pixels whose centre colour differs from a 4-neighbour's by more than kEdge (8-bit units) get
  // four more sub-pixel rays; the decision depends only on the centre samples, so it is deterministic.
  constexpr int kEdge = 3;
#pragma omp parallel for schedule(dynamic, 4)
  for (int v = 0; v < H; ++v) {
    for (int u = 0; u < W; ++u) {
      size_t i = size_t(v) * W + u;
      bool refine = false;
      if (options.antialias) {
        const int nb[4][2] = {{-1, 0}, {1, 0}, {0, -1}, {0, 1}};
        for (const auto& q : nb) {
          int uu = u + q[0], vv = v + q[1];
          if (uu < 0 || uu >= W || vv < 0 || vv >= H) continue;
          size_t j = size_t(vv) * W + uu;
          for (int c = 0; c < 3; ++c)
            if (std::abs(int(centre8[3 * i + c]) - int(centre8[3 * j + c])) > kEdge) refine = true;
        }
      }
      if (!refine) {
        for (int c = 0; c < 3; ++c) f.rgb[3 * i + c] = centre8[3 * i + c];
        continue;
      }
      Vec3 sum = centre[i];
      for (const auto& s : kSub) {
        Vec3 o, d;
        camera_ray(view, u + s[0], v + s[1], &o, &d);
        sum = sum + scene.radiance(o, d);
      }
      for (int c = 0; c < 3; ++c) f.rgb[3 * i + c] = tone(sum[c] / 5.0);
    }
  }
  return f;
}

}  // namespace mondi::synth
