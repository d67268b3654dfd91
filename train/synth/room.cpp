// Procedural indoor rooms (VOID-like): walls, floor, ceiling, furniture boxes, tables with thin legs,
// spheres, cylinders, poles and wall posters, lit by point lights below the ceiling, and a hand-held
// camera path that keeps every object at least kClearance away.
#include <algorithm>
#include <cmath>
#include <vector>

#include "train/synth/sequence.h"

namespace mondi::synth {
namespace {

constexpr double kPi = 3.141592653589793;
constexpr double kClearance = 0.3;   // metres between any camera centre and any object

struct Room {
  double hx, hy, height;
};

class Builder {
 public:
  Builder(Sequence& seq, Draw& draw, const Room& room, std::vector<Vec3> path)
      : seq_(seq), draw_(draw), room_(room), path_(std::move(path)) {}

  // Adds the group when all of it lies inside the room and away from the camera path.
  bool place(const std::vector<Primitive>& group) {
    for (const Primitive& p : group) {
      Vec3 lo, hi;
      primitive_bounds(p, &lo, &hi);
      if (lo.x < -room_.hx - 1e-6 || hi.x > room_.hx + 1e-6 || lo.y < -room_.hy - 1e-6 ||
          hi.y > room_.hy + 1e-6 || lo.z < -1e-6 || hi.z > room_.height + 1e-6)
        return false;
      for (const Vec3& c : path_) {
        Vec3 q{std::clamp(c.x, lo.x, hi.x), std::clamp(c.y, lo.y, hi.y), std::clamp(c.z, lo.z, hi.z)};
        if (norm(c - q) < kClearance) return false;
      }
    }
    for (const Primitive& p : group) seq_.scene.add(p);
    return true;
  }

  int material(MaterialStyle style) { return seq_.scene.add_material(draw_.material(style)); }

  // A floor position: anywhere, or against a random wall (then `yaw` is aligned with it).
  Vec3 floor_spot(double margin, bool against_wall, double* yaw) {
    if (!against_wall) {
      *yaw = draw_.uniform(0, kPi);
      return {draw_.uniform(-room_.hx + margin, room_.hx - margin), draw_.uniform(-room_.hy + margin, room_.hy - margin), 0};
    }
    int wall = draw_.below(4);
    *yaw = (wall < 2) ? 0.0 : kPi / 2;
    double along = draw_.uniform(-1, 1);
    switch (wall) {
      case 0: return {-room_.hx + margin + 0.01, along * (room_.hy - margin), 0};
      case 1: return {room_.hx - margin - 0.01, along * (room_.hy - margin), 0};
      case 2: return {along * (room_.hx - margin), -room_.hy + margin + 0.01, 0};
      default: return {along * (room_.hx - margin), room_.hy - margin - 0.01, 0};
    }
  }

  static Primitive box(Vec3 c, Vec3 half, double yaw, int m_side, int m_top) {
    Primitive p;
    p.shape = Shape::Box;
    p.center = c;
    p.half = half;
    p.yaw = yaw;
    for (int f = 0; f < 6; ++f) p.material[f] = m_side;
    p.material[5] = m_top;
    return p;
  }
  static Primitive sphere(Vec3 c, double r, int m) {
    Primitive p;
    p.shape = Shape::Sphere;
    p.center = c;
    p.half = {r, r, r};
    for (int& x : p.material) x = m;
    return p;
  }
  static Primitive cylinder(Vec3 c, double r, double half_height, int m_side, int m_cap) {
    Primitive p;
    p.shape = Shape::Cylinder;
    p.center = c;
    p.half = {r, r, half_height};
    for (int& x : p.material) x = m_cap;
    p.material[0] = m_side;
    return p;
  }

  void furniture_box() {
    for (int attempt = 0; attempt < 30; ++attempt) {
      double sx = draw_.uniform(0.3, 1.2), sy = draw_.uniform(0.3, 0.9), sz = draw_.uniform(0.3, 1.6);
      double yaw;
      Vec3 c = floor_spot(0.5 * std::max(sx, sy) + 0.02, draw_.chance(0.5), &yaw);
      c.z = sz / 2;
      int side = material(MaterialStyle::Object), top = draw_.chance(0.5) ? side : material(MaterialStyle::Object);
      std::vector<Primitive> g{box(c, {sx / 2, sy / 2, sz / 2}, yaw, side, top)};
      if (draw_.chance(0.4)) {  // something stacked on top
        double s = draw_.uniform(0.15, 0.45) * std::min(sx, sy);
        g.push_back(box(c + Vec3{0, 0, sz / 2 + s}, {s, s, s}, yaw + draw_.uniform(0, 1), material(MaterialStyle::Object),
                        material(MaterialStyle::Object)));
      }
      if (place(g)) return;
    }
  }

  void table() {
    for (int attempt = 0; attempt < 30; ++attempt) {
      double lx = draw_.uniform(0.8, 1.6), ly = draw_.uniform(0.5, 0.9), h = draw_.uniform(0.7, 0.78);
      double leg = draw_.uniform(0.02, 0.035), yaw;
      Vec3 c = floor_spot(0.5 * std::max(lx, ly) + 0.02, draw_.chance(0.3), &yaw);
      int m_top = material(draw_.chance(0.6) ? MaterialStyle::Object : MaterialStyle::Plain);
      int m_leg = material(MaterialStyle::Plain);
      std::vector<Primitive> g{box(c + Vec3{0, 0, h - 0.02}, {lx / 2, ly / 2, 0.02}, yaw, m_top, m_top)};
      double cy = std::cos(yaw), sy = std::sin(yaw);
      for (double ix : {-1.0, 1.0})
        for (double iy : {-1.0, 1.0}) {
          double x = ix * (lx / 2 - 0.06), y = iy * (ly / 2 - 0.06);
          g.push_back(cylinder(c + Vec3{cy * x - sy * y, sy * x + cy * y, (h - 0.04) / 2}, leg, (h - 0.04) / 2, m_leg, m_leg));
        }
      int items = draw_.below(3);
      for (int k = 0; k < items; ++k) {
        double x = draw_.uniform(-0.35, 0.35) * lx, y = draw_.uniform(-0.3, 0.3) * ly;
        Vec3 q = c + Vec3{cy * x - sy * y, sy * x + cy * y, h};
        if (draw_.chance(0.5)) {
          double r = draw_.uniform(0.05, 0.14);
          g.push_back(sphere(q + Vec3{0, 0, r}, r, material(MaterialStyle::Object)));
        } else {
          double s = draw_.uniform(0.05, 0.15);
          g.push_back(box(q + Vec3{0, 0, s}, {s, s * draw_.uniform(0.6, 1.4), s}, draw_.uniform(0, kPi),
                          material(MaterialStyle::Object), material(MaterialStyle::Object)));
        }
      }
      if (place(g)) return;
    }
  }

  void floor_sphere() {
    for (int attempt = 0; attempt < 30; ++attempt) {
      double r = draw_.uniform(0.12, 0.4), yaw;
      Vec3 c = floor_spot(r + 0.01, false, &yaw);
      c.z = r;
      if (place({sphere(c, r, material(MaterialStyle::Object))})) return;
    }
  }

  void floor_cylinder() {
    for (int attempt = 0; attempt < 30; ++attempt) {
      double r = draw_.uniform(0.1, 0.3), h = draw_.uniform(0.3, 1.1), yaw;
      Vec3 c = floor_spot(r + 0.01, draw_.chance(0.4), &yaw);
      c.z = h / 2;
      if (place({cylinder(c, r, h / 2, material(MaterialStyle::Object), material(MaterialStyle::Plain))})) return;
    }
  }

  void pole() {
    for (int attempt = 0; attempt < 30; ++attempt) {
      double r = draw_.uniform(0.012, 0.03), yaw;
      Vec3 c = floor_spot(0.3, false, &yaw);
      int m = material(MaterialStyle::Plain);
      std::vector<Primitive> g;
      if (draw_.chance(0.5)) {  // floor-to-ceiling pole
        g.push_back(cylinder(c + Vec3{0, 0, room_.height / 2}, r, room_.height / 2 - 1e-4, m, m));
      } else {                  // standing lamp: thin pole with a shade
        double h = draw_.uniform(1.3, 1.7), rs = draw_.uniform(0.12, 0.2);
        g.push_back(cylinder(c + Vec3{0, 0, h / 2}, r, h / 2, m, m));
        g.push_back(cylinder(c + Vec3{0, 0, h + rs * 0.6}, rs, rs * 0.6, material(MaterialStyle::Object), m));
        g.push_back(cylinder(c + Vec3{0, 0, 0.01}, 0.15, 0.01, m, m));
      }
      if (place(g)) return;
    }
  }

  void poster() {
    for (int attempt = 0; attempt < 30; ++attempt) {
      double w = draw_.uniform(0.4, 1.2), h = draw_.uniform(0.3, 0.9), z = draw_.uniform(1.0, 1.9), yaw;
      Vec3 c = floor_spot(0.011, true, &yaw);
      c.z = z;
      Material m = draw_.material(MaterialStyle::Object);
      if (m.pattern == Pattern::Flat) m.pattern = Pattern::Noise, m.freq = draw_.uniform(5.0, 30.0);
      int id = seq_.scene.add_material(m);
      Vec3 half = (yaw == 0.0) ? Vec3{0.01, w / 2, h / 2} : Vec3{w / 2, 0.01, h / 2};
      if (place({box(c, half, 0.0, id, id)})) return;
    }
  }

 private:
  Sequence& seq_;
  Draw& draw_;
  Room room_;
  std::vector<Vec3> path_;
};

Wave wave(Draw& d, Vec3 amplitude, double w_lo, double w_hi) {
  Wave w;
  w.amplitude = amplitude;
  w.omega = d.uniform(w_lo, w_hi);
  w.phase = d.uniform(0, 2 * kPi);
  return w;
}

Vec3 random_direction(Draw& d) {
  Vec3 v{d.uniform(-1, 1), d.uniform(-1, 1), d.uniform(-1, 1)};
  return normalized(v + Vec3{1e-3, 0, 0});
}

}  // namespace

Sequence make_room(const Rng& rng, int n_samples) {
  Draw d(rng);
  Sequence seq;
  seq.delta = 1.0 / 3.0;  // VOID: 10 frames at 30 Hz
  seq.spacing = 1.7;
  seq.first_time = 2.0;
  Room room{d.uniform(4.0, 6.5) / 2, d.uniform(3.5, 5.5) / 2, d.uniform(2.5, 3.0)};
  Scene& sc = seq.scene;
  sc.noise = NoiseTable(Rng(rng.seed(), stream_id("synth-noise", rng.stream())));

  int wall = sc.add_material(d.material(MaterialStyle::Wall));
  int accent = d.chance(0.6) ? sc.add_material(d.material(MaterialStyle::Wall)) : wall;
  int floor = sc.add_material(d.material(MaterialStyle::Floor));
  int ceiling = sc.add_material(d.material(MaterialStyle::Ceiling));
  Primitive shell;
  shell.shape = Shape::Room;
  shell.center = {0, 0, room.height / 2};
  shell.half = {room.hx, room.hy, room.height / 2};
  for (int f = 0; f < 4; ++f) shell.material[f] = wall;
  shell.material[d.below(4)] = accent;
  shell.material[4] = floor;
  shell.material[5] = ceiling;
  sc.add(shell);

  // The camera wanders around an off-centre spot and looks at a target circling the room's
  // perimeter, so views alternate between close-ups and views across the room.
  Trajectory& tr = seq.trajectory;
  double ax = room.hx - 0.7, ay = room.hy - 0.7;
  tr.origin = {d.uniform(-0.6, 0.6) * ax, d.uniform(-0.6, 0.6) * ay, d.uniform(0.9, 1.5)};
  tr.position_waves = {wave(d, {0.28 * ax, 0, 0}, 0.1, 0.2), wave(d, {0, 0.28 * ay, 0}, 0.09, 0.18),
                       wave(d, {0, 0, 0.15}, 0.2, 0.4), wave(d, {0.1 * ax, 0.1 * ay, 0}, 0.3, 0.5),
                       wave(d, random_direction(d) * 0.008, 4.0, 9.0), wave(d, random_direction(d) * 0.006, 4.0, 9.0)};
  tr.look_at = true;
  double omega = d.sign() * d.uniform(0.1, 0.2), phase = d.uniform(0, 2 * kPi);
  tr.target_origin = {0, 0, d.uniform(0.5, 1.2)};
  tr.target_waves = {Wave{{room.hx - 0.2, 0, 0}, omega, phase}, Wave{{0, room.hy - 0.2, 0}, omega, phase + kPi / 2},
                     wave(d, {0, 0, d.uniform(0.2, 0.6)}, 0.15, 0.3), wave(d, {0.3, 0.3, 0}, 0.2, 0.4)};
  tr.yaw_waves = {wave(d, {d.uniform(0.03, 0.08), 0, 0}, 0.2, 0.5), wave(d, {0.003, 0, 0}, 5.0, 8.0)};
  tr.pitch_waves = {wave(d, {d.uniform(0.02, 0.06), 0, 0}, 0.15, 0.35), wave(d, {0.003, 0, 0}, 5.0, 8.0)};
  tr.roll0 = d.uniform(-0.03, 0.03);
  tr.roll_waves = {wave(d, {d.uniform(0.01, 0.04), 0, 0}, 0.2, 0.4), wave(d, {0.002, 0, 0}, 5.0, 8.0)};

  std::vector<Vec3> path;
  double t_end = seq.time(std::max(n_samples, 1) - 1) + seq.delta + 0.05;
  for (double t = 0; t <= t_end; t += 0.05) path.push_back(tr.position(t));
  Builder b(seq, d, room, path);
  int n_box = 3 + d.below(4), n_table = 1 + d.below(2), n_sphere = 1 + d.below(3), n_cyl = 1 + d.below(3),
      n_pole = 1 + d.below(3), n_poster = 2 + d.below(3);
  for (int i = 0; i < n_box; ++i) b.furniture_box();
  for (int i = 0; i < n_table; ++i) b.table();
  for (int i = 0; i < n_sphere; ++i) b.floor_sphere();
  for (int i = 0; i < n_cyl; ++i) b.floor_cylinder();
  for (int i = 0; i < n_pole; ++i) b.pole();
  for (int i = 0; i < n_poster; ++i) b.poster();

  sc.ambient = Vec3{1.0, 1.0, 1.0} * d.uniform(0.15, 0.25);
  int n_lights = 2 + d.below(2);
  for (int i = 0; i < n_lights; ++i) {
    PointLight l;
    l.position = {d.uniform(-room.hx + 0.6, room.hx - 0.6), d.uniform(-room.hy + 0.6, room.hy - 0.6), room.height - 0.25};
    double p = d.uniform(0.9, 1.4) / n_lights * 2.0;
    l.power = Vec3{1.0, d.uniform(0.9, 0.97), d.uniform(0.75, 0.9)} * p;
    l.radius = d.uniform(2.5, 3.5);
    sc.lights.push_back(l);
  }
  sc.finalize();
  return seq;
}

}  // namespace mondi::synth
