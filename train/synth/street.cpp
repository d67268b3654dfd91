// Procedural streets (KITTI-like): a road along world +x with lane markings, raised sidewalks,
// building blocks with window facades, parked cars, poles and trees, lit by a sun and sky ambient,
// and a car-mounted camera 1.65 m above the road driving forward at 6–12 m/s.
#include <algorithm>
#include <cmath>
#include <vector>

#include "train/synth/sequence.h"

namespace mondi::synth {
namespace {

constexpr double kPi = 3.141592653589793;

Primitive box(Vec3 lo, Vec3 hi, int m_side, int m_top) {
  Primitive p;
  p.shape = Shape::Box;
  p.center = (lo + hi) * 0.5;
  p.half = (hi - lo) * 0.5;
  for (int& x : p.material) x = m_side;
  p.material[5] = m_top;
  return p;
}

Primitive cylinder(Vec3 base, double r, double h, int m) {
  Primitive p;
  p.shape = Shape::Cylinder;
  p.center = base + Vec3{0, 0, h / 2};
  p.half = {r, r, h / 2};
  for (int& x : p.material) x = m;
  return p;
}

Primitive sphere(Vec3 c, double r, int m) {
  Primitive p;
  p.shape = Shape::Sphere;
  p.center = c;
  p.half = {r, r, r};
  for (int& x : p.material) x = m;
  return p;
}

Wave wave(Draw& d, Vec3 amplitude, double w_lo, double w_hi) {
  return Wave{amplitude, d.uniform(w_lo, w_hi), d.uniform(0, 2 * kPi)};
}

}  // namespace

Sequence make_street(const Rng& rng, int n_samples) {
  Draw d(rng);
  Sequence seq;
  seq.delta = 0.1;  // KITTI: adjacent frames at 10 Hz
  seq.spacing = 0.6;
  seq.first_time = 1.0;
  Scene& sc = seq.scene;
  sc.noise = NoiseTable(Rng(rng.seed(), stream_id("synth-noise", rng.stream())));

  double speed = d.uniform(6.0, 12.0);
  double duration = seq.time(std::max(n_samples, 1) - 1) + seq.delta;
  double x0 = -30.0, x1 = speed * duration + 130.0;  // scenery well beyond the 80 m depth range
  double road = d.uniform(4.5, 6.5);                 // half width of the road
  double walk = d.uniform(2.0, 4.0);                 // sidewalk width
  double lane_y = -road * d.uniform(0.2, 0.3);        // drive on the right half, clear of parked cars

  int m_road = sc.add_material(d.material(MaterialStyle::Road));
  Material paint;
  paint.c1 = {0.85, 0.85, 0.8};
  int m_paint = sc.add_material(paint);
  Material kerb = d.material(MaterialStyle::Plain);
  kerb.pattern = Pattern::Tiles;
  kerb.freq = d.uniform(1.0, 2.0);
  kerb.c2 = kerb.c1 * 0.6;
  kerb.grain = 0.15;
  int m_walk = sc.add_material(kerb);
  Material ground = d.material(MaterialStyle::Foliage);
  ground.c1 = ground.c1 * 1.3;
  int m_ground = sc.add_material(ground);

  sc.add(box({x0, -road, -0.5}, {x1, road, 0.0}, m_road, m_road));
  for (double s : {-1.0, 1.0}) {
    double a = s * road, b = s * (road + walk);
    sc.add(box({x0, std::min(a, b), -0.5}, {x1, std::max(a, b), 0.15}, m_walk, m_walk));
    double c = s * 60.0;
    sc.add(box({x0, std::min(b, c), -0.5}, {x1, std::max(b, c), 0.0}, m_ground, m_ground));
  }
  double dash = d.uniform(2.0, 4.0), gap = d.uniform(3.0, 6.0);
  for (double x = x0 + d.uniform(0, gap); x < x1; x += dash + gap)
    sc.add(box({x, -0.07, 0.0}, {x + dash, 0.07, 0.01}, m_paint, m_paint));

  // Building blocks with gaps, on both sides.
  for (double s : {-1.0, 1.0}) {
    double x = x0;
    while (x < x1) {
      double len = d.uniform(8.0, 25.0), depth = d.uniform(8.0, 15.0), height = d.uniform(5.0, 22.0);
      double set_back = d.uniform(0.0, 4.0);
      double y_in = s * (road + walk + set_back), y_out = s * (road + walk + set_back + depth);
      int facade = sc.add_material(d.material(MaterialStyle::Facade));
      int roof = sc.add_material(d.material(MaterialStyle::Plain));
      if (d.chance(0.85))
        sc.add(box({x, std::min(y_in, y_out), 0.0}, {x + len, std::max(y_in, y_out), height}, facade, roof));
      x += len + (d.chance(0.5) ? d.uniform(1.0, 8.0) : 0.0);
    }
  }

  // Parked cars along both kerbs (body, cabin, dark underbody).
  for (double s : {-1.0, 1.0}) {
    double x = x0 + d.uniform(0, 10);
    while (x < x1) {
      if (d.chance(0.6)) {
        double len = d.uniform(3.8, 4.8), wid = d.uniform(1.6, 1.9), yc = s * (road - wid / 2 - d.uniform(0.2, 0.5));
        int body = sc.add_material(d.material(MaterialStyle::Car));
        Material glass;
        glass.c1 = {0.08, 0.1, 0.12};
        glass.c2 = {0.2, 0.25, 0.3};
        glass.pattern = Pattern::Noise;
        glass.freq = 2.0;
        int m_glass = sc.add_material(glass);
        Material under;
        under.c1 = {0.05, 0.05, 0.05};
        int m_under = sc.add_material(under);
        sc.add(box({x, yc - wid / 2 + 0.1, 0.05}, {x + len, yc + wid / 2 - 0.1, 0.35}, m_under, m_under));
        sc.add(box({x, yc - wid / 2, 0.35}, {x + len, yc + wid / 2, 0.85}, body, body));
        double c0 = x + len * d.uniform(0.2, 0.3), c1 = x + len * d.uniform(0.7, 0.8);
        sc.add(box({c0, yc - wid / 2 + 0.1, 0.85}, {c1, yc + wid / 2 - 0.1, 1.4}, m_glass, body));
      }
      x += d.uniform(5.5, 12.0);
    }
  }

  // Poles (street lights, signs) and trees on the sidewalks.
  int m_pole = sc.add_material(d.material(MaterialStyle::Plain));
  for (double s : {-1.0, 1.0}) {
    for (double x = x0 + d.uniform(0, 20); x < x1; x += d.uniform(12.0, 30.0)) {
      double y = s * (road + d.uniform(0.3, 0.8));
      double h = d.uniform(3.0, 8.0);
      sc.add(cylinder({x, y, 0.15}, d.uniform(0.05, 0.12), h, m_pole));
      if (d.chance(0.4)) {
        int sign = sc.add_material(d.material(MaterialStyle::Object));
        sc.add(box({x - 0.05, y - 0.4, 0.15 + h - 0.9}, {x + 0.05, y + 0.4, 0.15 + h - 0.1}, sign, sign));
      }
    }
    for (double x = x0 + d.uniform(0, 15); x < x1; x += d.uniform(8.0, 25.0)) {
      double y = s * (road + walk * d.uniform(0.5, 0.9));
      double h = d.uniform(2.0, 3.5), r = d.uniform(1.0, 2.2);
      int bark = sc.add_material(d.material(MaterialStyle::Plain));
      sc.add(cylinder({x, y, 0.15}, d.uniform(0.12, 0.25), h, bark));
      sc.add(sphere({x, y, 0.15 + h + r * 0.8}, r, sc.add_material(d.material(MaterialStyle::Foliage))));
    }
  }

  double el = d.uniform(25, 60) * kPi / 180, az = d.uniform(0, 2 * kPi);
  sc.sun = true;
  sc.sun_dir = {std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el)};
  sc.sun_power = Vec3{1.0, 0.96, 0.88} * d.uniform(0.8, 1.0);
  sc.ambient = Vec3{0.8, 0.85, 1.0} * d.uniform(0.3, 0.4);

  Trajectory& tr = seq.trajectory;
  tr.origin = {0.0, lane_y, 1.65};
  tr.velocity = {speed, 0, 0};
  tr.position_waves = {wave(d, {0, d.uniform(0.1, 0.3), 0}, 0.1, 0.3), wave(d, {0, 0, 0.01}, 2.0, 4.0)};
  tr.yaw0 = 0;
  tr.yaw_waves = {wave(d, {d.uniform(0.01, 0.04), 0, 0}, 0.2, 0.6)};
  tr.pitch0 = d.uniform(-0.02, 0.0);
  tr.pitch_waves = {wave(d, {0.004, 0, 0}, 1.0, 3.0)};
  tr.roll_waves = {wave(d, {0.003, 0, 0}, 1.0, 3.0)};
  sc.finalize();
  return seq;
}

}  // namespace mondi::synth
