#include "train/synth/sparse_points.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numeric>
#include <stdexcept>
#include <string>

namespace mondi::synth {

std::vector<float> vio_sparse_depth(const Frame& frame, int n_points, const Rng& rng, double noise_rel) {
  if (n_points < 0) throw std::invalid_argument("vio_sparse_depth: negative point count " + std::to_string(n_points));
  const int H = frame.height, W = frame.width;
  const size_t N = size_t(H) * W;
  std::vector<float> grey(N), gx(N, 0.f), gy(N, 0.f), score(N, 0.f);
  for (size_t i = 0; i < N; ++i)
    grey[i] = 0.299f * frame.rgb[3 * i] + 0.587f * frame.rgb[3 * i + 1] + 0.114f * frame.rgb[3 * i + 2];
  auto at = [&](int y, int x) { return grey[size_t(y) * W + x]; };
  for (int y = 1; y + 1 < H; ++y)
    for (int x = 1; x + 1 < W; ++x) {
      size_t i = size_t(y) * W + x;
      gx[i] = (at(y - 1, x + 1) + 2 * at(y, x + 1) + at(y + 1, x + 1)) - (at(y - 1, x - 1) + 2 * at(y, x - 1) + at(y + 1, x - 1));
      gy[i] = (at(y + 1, x - 1) + 2 * at(y + 1, x) + at(y + 1, x + 1)) - (at(y - 1, x - 1) + 2 * at(y - 1, x) + at(y - 1, x + 1));
    }
  constexpr int kBorder = 3;
  for (int y = kBorder; y < H - kBorder; ++y)
    for (int x = kBorder; x < W - kBorder; ++x) {
      double sxx = 0, syy = 0, sxy = 0;
      for (int dy = -2; dy <= 2; ++dy)
        for (int dx = -2; dx <= 2; ++dx) {
          size_t j = size_t(y + dy) * W + x + dx;
          sxx += double(gx[j]) * gx[j];
          syy += double(gy[j]) * gy[j];
          sxy += double(gx[j]) * gy[j];
        }
      double h = 0.5 * (sxx - syy);
      score[size_t(y) * W + x] = float(0.5 * (sxx + syy) - std::sqrt(h * h + sxy * sxy));
    }

  struct Candidate {
    double key;
    uint32_t index;
  };
  std::vector<Candidate> corners, rest;
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      size_t i = size_t(y) * W + x;
      if (!(frame.depth[i] > 0)) continue;
      double jitter = 0.75 + 0.5 * rng.uniform(i);
      bool peak = score[i] > 1.0f;
      for (int dy = -1; dy <= 1 && peak; ++dy)
        for (int dx = -1; dx <= 1 && peak; ++dx) {
          int yy = y + dy, xx = x + dx;
          if ((dy || dx) && yy >= 0 && yy < H && xx >= 0 && xx < W && score[size_t(yy) * W + xx] > score[i]) peak = false;
        }
      if (peak) corners.push_back({score[i] * jitter, uint32_t(i)});
      else rest.push_back({rng.uniform(N + i) * (1.0 + std::hypot(gx[i], gy[i]) / 16.0), uint32_t(i)});
    }
  auto by_key = [](const Candidate& a, const Candidate& b) { return a.key > b.key || (a.key == b.key && a.index < b.index); };
  std::sort(corners.begin(), corners.end(), by_key);
  std::sort(rest.begin(), rest.end(), by_key);

  std::vector<float> out(N, 0.f);
  std::vector<uint8_t> taken(N, 0);
  int count = 0;
  constexpr int kSpacing = 2;
  auto isolated = [&](uint32_t index, int r) {
    int y = int(index / W), x = int(index % W);
    for (int dy = -r; dy <= r; ++dy)
      for (int dx = -r; dx <= r; ++dx) {
        int yy = y + dy, xx = x + dx;
        if (yy >= 0 && yy < H && xx >= 0 && xx < W && taken[size_t(yy) * W + xx]) return false;
      }
    return true;
  };
  for (const Candidate& c : corners) {
    if (count >= n_points) break;
    if (!isolated(c.index, kSpacing)) continue;
    taken[c.index] = 1;
    ++count;
  }
  // Top-up: random pixels, favouring gradients, first 1 px apart, then anywhere.
  for (int spacing : {1, 0}) {
    for (const Candidate& c : rest) {
      if (count >= n_points) break;
      if (taken[c.index] || (spacing && !isolated(c.index, spacing))) continue;
      taken[c.index] = 1;
      ++count;
    }
  }
  for (size_t i = 0; i < N; ++i) {
    if (!taken[i]) continue;
    double z = frame.depth[i];
    if (noise_rel > 0) z *= std::max(0.05, 1.0 + noise_rel * rng.normal(2 * N + i));
    out[i] = float(z);
  }
  return out;
}

std::vector<Vec3> lidar_scan(const Scene& scene, const Rigid& camera_to_world, const LidarConfig& config,
                             int n_azimuth, double half_fov) {
  constexpr double kDeg = 3.141592653589793 / 180.0;
  std::vector<Vec3> points;
  Vec3 origin = camera_to_world.apply(config.offset_in_camera);
  for (int l = 0; l < config.lines; ++l) {
    double e = (config.elevation_top_deg +
                (config.elevation_bottom_deg - config.elevation_top_deg) * l / std::max(1, config.lines - 1)) * kDeg;
    for (int a = 0; a < n_azimuth; ++a) {
      double az = -half_fov + 2.0 * half_fov * (a + 0.5) / n_azimuth;
      Vec3 dir_cam{std::cos(e) * std::sin(az), -std::sin(e), std::cos(e) * std::cos(az)};
      Vec3 dir = camera_to_world.R * dir_cam;
      Hit hit;
      if (scene.intersect(origin, dir, 1e-6, config.max_depth * 2.0, &hit)) points.push_back(origin + dir * hit.t);
    }
  }
  return points;
}

std::vector<float> project_points(const std::vector<Vec3>& world_points, const View& view, double max_depth) {
  const int H = view.height, W = view.width;
  std::vector<float> out(size_t(H) * W, 0.f);
  Rigid world_to_camera = view.camera_to_world.inverse();
  for (const Vec3& p : world_points) {
    Vec3 q = world_to_camera.apply(p);
    if (!(q.z > 0) || q.z > max_depth) continue;
    long u = std::lround(view.K.fx * q.x / q.z + view.K.cx), v = std::lround(view.K.fy * q.y / q.z + view.K.cy);
    if (u < 0 || u >= W || v < 0 || v >= H) continue;
    float& z = out[size_t(v) * W + u];
    if (z == 0.f || q.z < z) z = float(q.z);
  }
  return out;
}

std::vector<Vec3> lidar_scan_for_density(const Scene& scene, const View& view, const LidarConfig& config) {
  double half_fov = std::atan((view.width / 2.0 + 2.0) / view.K.fx);
  double target = config.density * view.height * view.width;
  int n_az = std::max(16, int(target / std::max(1, config.lines / 2)));
  auto count = [&](const std::vector<Vec3>& pts) {
    std::vector<float> m = project_points(pts, view, config.max_depth);
    return double(std::count_if(m.begin(), m.end(), [](float z) { return z > 0; }));
  };
  std::vector<Vec3> pts = lidar_scan(scene, view.camera_to_world, config, n_az, half_fov);
  double got = count(pts);
  if (got > 0) {
    int refined = std::clamp(int(std::lround(n_az * target / got)), 16, 8 * view.width);
    if (refined != n_az) pts = lidar_scan(scene, view.camera_to_world, config, refined, half_fov);
  }
  return pts;
}

}  // namespace mondi::synth
