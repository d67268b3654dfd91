#include "train/synth/texture.h"

#include <algorithm>
#include <cmath>

namespace mondi::synth {
namespace {

double smooth(double t) { return t * t * (3.0 - 2.0 * t); }
double frac(double x) { return x - std::floor(x); }
constexpr double kTwoPi = 6.283185307179586;

Vec3 hsv(double h, double s, double v) {
  h = frac(h) * 6.0;
  int i = int(h);
  double f = h - i, p = v * (1 - s), q = v * (1 - s * f), t = v * (1 - s * (1 - f));
  switch (i) {
    case 0: return {v, t, p};
    case 1: return {q, v, p};
    case 2: return {p, v, t};
    case 3: return {p, q, v};
    case 4: return {t, p, v};
    default: return {v, p, q};
  }
}

}  // namespace

NoiseTable::NoiseTable(const Rng& rng) : v_(kSize) {
  for (int i = 0; i < kSize; ++i) v_[i] = float(rng.uniform(uint64_t(i)));
}

double NoiseTable::lattice(int64_t i, int64_t j, int64_t k) const {
  uint64_t h = uint64_t(i) * 0x9E3779B185EBCA87ull ^ uint64_t(j) * 0xC2B2AE3D27D4EB4Full ^
               uint64_t(k) * 0x165667B19E3779F9ull;
  h ^= h >> 29;
  h *= 0xBF58476D1CE4E5B9ull;
  h ^= h >> 32;
  return v_[h & (kSize - 1)];
}

double NoiseTable::value(Vec3 p) const {
  double fx = std::floor(p.x), fy = std::floor(p.y), fz = std::floor(p.z);
  int64_t i = int64_t(fx), j = int64_t(fy), k = int64_t(fz);
  double u = smooth(p.x - fx), v = smooth(p.y - fy), w = smooth(p.z - fz);
  double c[2][2];
  for (int a = 0; a < 2; ++a)
    for (int b = 0; b < 2; ++b)
      c[a][b] = lattice(i + a, j + b, k) * (1 - w) + lattice(i + a, j + b, k + 1) * w;
  double y0 = c[0][0] * (1 - v) + c[0][1] * v, y1 = c[1][0] * (1 - v) + c[1][1] * v;
  return y0 * (1 - u) + y1 * u;
}

double NoiseTable::fbm(Vec3 p, int octaves) const {
  double sum = 0, amp = 1, total = 0;
  for (int o = 0; o < octaves; ++o) {
    sum += amp * value(p);
    total += amp;
    p = p * 2.03 + Vec3{17.1, 5.3, 11.7};
    amp *= 0.5;
  }
  return sum / total;
}

Vec3 Material::albedo(const NoiseTable& noise, Vec3 p, Vec3 n) const {
  Vec3 q = (p + offset) * freq;
  Vec3 a = c1;
  switch (pattern) {
    case Pattern::Flat: break;
    case Pattern::Noise: {
      double s = noise.fbm(q, octaves);
      a = lerp(c1, c2, std::clamp((s - 0.5) * 1.8 + 0.5, 0.0, 1.0));
      break;
    }
    case Pattern::Checker: {
      int s = int(std::floor(q.x) + std::floor(q.y) + std::floor(q.z));
      a = (s & 1) ? c2 : c1;
      break;
    }
    case Pattern::Stripes: {
      double s = 0.5 + 0.5 * std::sin(kTwoPi * (dot(q, axis) + warp * noise.fbm(q * 0.5, octaves)));
      a = lerp(c1, c2, s);
      break;
    }
    case Pattern::Rings: {
      Vec3 r = q - axis * dot(q, axis);
      double s = frac(norm(r) + warp * noise.fbm(q, octaves));
      a = lerp(c1, c2, smooth(s < 0.5 ? 2 * s : 2 - 2 * s));
      break;
    }
    case Pattern::Tiles: {
      bool grout = false;
      double jitter = warp * (noise.value(q * 3.0) - 0.5);
      for (int d = 0; d < 3; ++d)
        if (std::fabs(n[d]) < 0.5 && frac(q[d] + jitter * 0.1) < width) grout = true;
      a = grout ? c2 : c1;
      break;
    }
    case Pattern::Windows: {
      bool window = true;
      for (int d = 0; d < 3; ++d) {
        if (std::fabs(n[d]) >= 0.5) continue;
        double f = frac(q[d]);
        if (f < width || f > 1.0 - width) window = false;
      }
      a = window ? lerp(c2, c2 * 1.8, noise.value(q * 0.7)) : c1;
      break;
    }
  }
  if (grain > 0) a = a * (1.0 - grain + 2.0 * grain * noise.fbm(q * 7.0 + Vec3{3.3, 1.1, 7.7}, 2));
  return a;
}

Material random_material(const Rng& rng, uint64_t base, MaterialStyle style) {
  auto u = [&](int k, double lo, double hi) { return rng.uniform(base + uint64_t(k), lo, hi); };
  Material m;
  double hue = u(0, 0, 1);
  Vec3 axes[3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  m.axis = axes[rng.below(base + 1, 3)];
  m.offset = {u(2, 0, 50), u(3, 0, 50), u(4, 0, 50)};
  m.octaves = 1 + int(rng.below(base + 5, 5));
  double pick = u(6, 0, 1);
  switch (style) {
    case MaterialStyle::Plain:
      m.pattern = Pattern::Flat;
      m.c1 = hsv(hue, u(7, 0.0, 0.35), u(8, 0.55, 0.9));
      break;
    case MaterialStyle::Wall:
      m.c1 = hsv(hue, u(7, 0.05, 0.35), u(8, 0.55, 0.9));
      m.c2 = m.c1 * u(9, 0.45, 0.8);
      if (pick < 0.25) {
        m.pattern = Pattern::Flat;  // painted wall without texture
      } else if (pick < 0.6) {
        m.pattern = Pattern::Noise;
        m.freq = u(10, 1.0, 12.0);
      } else if (pick < 0.8) {
        m.pattern = Pattern::Stripes;  // wallpaper
        m.axis = rng.below(base + 11, 2) ? Vec3{0, 0, 1} : Vec3{1, 0, 0} * 0.7071 + Vec3{0, 1, 0} * 0.7071;
        m.freq = u(12, 2.0, 10.0);
        m.warp = u(13, 0.0, 0.6);
      } else {
        m.pattern = Pattern::Tiles;  // brick / panel wall
        m.freq = u(10, 1.5, 5.0);
        m.width = u(14, 0.04, 0.12);
        m.c2 = m.c1 * 0.45;
        m.grain = 0.15;
      }
      break;
    case MaterialStyle::Floor:
      m.c1 = hsv(u(7, 0.02, 0.12), u(8, 0.2, 0.6), u(9, 0.35, 0.75));
      m.c2 = hsv(u(10, 0.0, 1.0), u(11, 0.0, 0.4), u(12, 0.15, 0.6));
      if (pick < 0.3) {
        m.pattern = Pattern::Checker;
        m.freq = u(13, 1.5, 4.0);
        m.grain = 0.12;
      } else if (pick < 0.6) {
        m.pattern = Pattern::Stripes;  // floorboards
        m.axis = rng.below(base + 14, 2) ? Vec3{1, 0, 0} : Vec3{0, 1, 0};
        m.freq = u(15, 3.0, 8.0);
        m.warp = u(16, 0.2, 1.2);
        m.c2 = m.c1 * 0.6;
        m.grain = 0.2;
      } else if (pick < 0.8) {
        m.pattern = Pattern::Tiles;
        m.freq = u(13, 1.5, 4.0);
        m.width = 0.05;
        m.grain = 0.1;
      } else {
        m.pattern = Pattern::Noise;  // carpet
        m.freq = u(13, 4.0, 25.0);
      }
      break;
    case MaterialStyle::Ceiling:
      m.pattern = pick < 0.75 ? Pattern::Flat : Pattern::Tiles;
      m.c1 = hsv(hue, u(7, 0.0, 0.08), u(8, 0.8, 0.95));
      m.c2 = m.c1 * 0.7;
      m.freq = 1.6;
      m.width = 0.03;
      break;
    case MaterialStyle::Object:
      m.c1 = hsv(hue, u(7, 0.2, 0.9), u(8, 0.3, 0.95));
      m.c2 = hsv(frac(hue + u(9, 0.1, 0.5)), u(10, 0.1, 0.9), u(11, 0.1, 0.9));
      if (pick < 0.2) {
        m.pattern = Pattern::Flat;
      } else if (pick < 0.45) {
        m.pattern = Pattern::Noise;
        m.freq = u(12, 2.0, 30.0);
      } else if (pick < 0.6) {
        m.pattern = Pattern::Checker;
        m.freq = u(12, 4.0, 20.0);
      } else if (pick < 0.8) {
        m.pattern = Pattern::Stripes;
        m.freq = u(12, 3.0, 25.0);
        m.warp = u(13, 0.0, 0.8);
      } else {
        m.pattern = Pattern::Rings;
        m.freq = u(12, 4.0, 15.0);
        m.warp = u(13, 0.2, 1.0);
        m.c2 = m.c1 * 0.55;
      }
      break;
    case MaterialStyle::Facade:
      m.c1 = hsv(u(7, 0.0, 0.15), u(8, 0.05, 0.5), u(9, 0.35, 0.85));
      m.c2 = hsv(u(10, 0.5, 0.7), u(11, 0.1, 0.4), u(12, 0.1, 0.35));  // dark windows
      m.pattern = Pattern::Windows;
      m.freq = u(13, 0.25, 0.45);
      m.width = u(14, 0.15, 0.3);
      m.warp = 0.0;
      m.grain = 0.15;
      break;
    case MaterialStyle::Road:
      m.pattern = Pattern::Noise;
      m.c1 = hsv(0.0, 0.0, u(7, 0.25, 0.35));
      m.c2 = hsv(0.0, 0.0, u(8, 0.12, 0.2));
      m.freq = u(9, 3.0, 8.0);
      m.octaves = 4;
      m.grain = 0.2;
      break;
    case MaterialStyle::Car:
      m.pattern = pick < 0.7 ? Pattern::Flat : Pattern::Noise;
      m.c1 = hsv(hue, u(7, 0.0, 0.9), u(8, 0.2, 0.9));
      m.c2 = m.c1 * 0.6;
      m.freq = 3.0;
      break;
    case MaterialStyle::Foliage:
      m.pattern = Pattern::Noise;
      m.c1 = hsv(u(7, 0.2, 0.35), u(8, 0.5, 0.8), u(9, 0.25, 0.5));
      m.c2 = hsv(u(10, 0.2, 0.35), u(11, 0.5, 0.9), u(12, 0.05, 0.2));
      m.freq = u(13, 4.0, 10.0);
      m.octaves = 4;
      break;
  }
  return m;
}

}  // namespace mondi::synth
