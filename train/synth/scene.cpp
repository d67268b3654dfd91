#include "train/synth/scene.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <stdexcept>

namespace mondi::synth {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

Vec3 rot_z(Vec3 v, double c, double s) { return {c * v.x - s * v.y, s * v.x + c * v.y, v.z}; }

// Slab test of o + t d against the box [-h, h] (local frame). Returns t_near/t_far and the axes
// (with sign) where they occur.
bool slabs(Vec3 o, Vec3 d, Vec3 h, double* tn, double* tf, int* axis_n, int* axis_f) {
  double t0 = -kInf, t1 = kInf;
  int a0 = 0, a1 = 0;
  for (int k = 0; k < 3; ++k) {
    double ok = o[k], dk = d[k], hk = h[k];
    if (dk == 0.0) {
      if (ok < -hk || ok > hk) return false;
      continue;
    }
    double inv = 1.0 / dk;
    double ta = (-hk - ok) * inv, tb = (hk - ok) * inv;
    int fa = 2 * k, fb = 2 * k + 1;  // face index of -h / +h
    if (ta > tb) {
      std::swap(ta, tb);
      std::swap(fa, fb);
    }
    if (ta > t0) {
      t0 = ta;
      a0 = fa;
    }
    if (tb < t1) {
      t1 = tb;
      a1 = fb;
    }
  }
  if (t0 > t1) return false;
  *tn = t0;
  *tf = t1;
  *axis_n = a0;
  *axis_f = a1;
  return true;
}

Vec3 face_normal(int face) {
  Vec3 n;
  double s = (face & 1) ? 1.0 : -1.0;
  if (face / 2 == 0) n.x = s;
  else if (face / 2 == 1) n.y = s;
  else n.z = s;
  return n;
}

// Nearest intersection of one primitive with t in (tmin, tmax).
bool hit_primitive(const Primitive& p, Vec3 o, Vec3 d, double tmin, double tmax, Hit* hit) {
  switch (p.shape) {
    case Shape::Box:
    case Shape::Room: {
      double c = p.cos_yaw, s = p.sin_yaw;
      Vec3 lo = rot_z(o - p.center, c, -s), ld = rot_z(d, c, -s);
      double tn, tf;
      int fn, ff;
      if (!slabs(lo, ld, p.half, &tn, &tf, &fn, &ff)) return false;
      double t;
      int face;
      Vec3 n;
      if (p.shape == Shape::Box) {
        if (!(tn > tmin && tn < tmax)) return false;
        t = tn;
        face = fn;
        n = face_normal(fn);
      } else {
        if (!(tf > tmin && tf < tmax)) return false;
        t = tf;
        face = ff;
        n = -face_normal(ff);  // seen from inside
      }
      hit->t = t;
      hit->normal = rot_z(n, c, s);
      hit->material = p.material[face];
      return true;
    }
    case Shape::Sphere: {
      double r = p.half.x;
      Vec3 oc = o - p.center;
      double a = dot(d, d), b = dot(oc, d), cc = dot(oc, oc) - r * r;
      double disc = b * b - a * cc;
      if (disc < 0) return false;
      double sq = std::sqrt(disc);
      double t = (-b - sq) / a;
      if (!(t > tmin)) t = (-b + sq) / a;
      if (!(t > tmin && t < tmax)) return false;
      hit->t = t;
      hit->normal = (oc + d * t) * (1.0 / r);
      hit->material = p.material[0];
      return true;
    }
    case Shape::Cylinder: {
      double r = p.half.x, h = p.half.z;
      Vec3 oc = o - p.center;
      double best = kInf;
      Vec3 bn;
      int bm = 0;
      double a = d.x * d.x + d.y * d.y;
      if (a > 0) {
        double b = oc.x * d.x + oc.y * d.y, cc = oc.x * oc.x + oc.y * oc.y - r * r;
        double disc = b * b - a * cc;
        if (disc >= 0) {
          double sq = std::sqrt(disc);
          for (double t : {(-b - sq) / a, (-b + sq) / a}) {
            double z = oc.z + d.z * t;
            if (t > tmin && t < tmax && t < best && z >= -h && z <= h) {
              best = t;
              bn = Vec3{oc.x + d.x * t, oc.y + d.y * t, 0} * (1.0 / r);
              bm = p.material[0];
              break;
            }
          }
        }
      }
      if (d.z != 0) {
        for (int side : {-1, 1}) {
          double t = (side * h - oc.z) / d.z;
          double x = oc.x + d.x * t, y = oc.y + d.y * t;
          if (t > tmin && t < tmax && t < best && x * x + y * y <= r * r) {
            best = t;
            bn = {0, 0, double(side)};
            bm = p.material[side > 0 ? 5 : 4];
          }
        }
      }
      if (best == kInf) return false;
      hit->t = best;
      hit->normal = bn;
      hit->material = bm;
      return true;
    }
  }
  return false;
}

}  // namespace

void primitive_bounds(const Primitive& p, Vec3* lo, Vec3* hi) {
  Vec3 e;
  switch (p.shape) {
    case Shape::Box: {
      double c = std::fabs(std::cos(p.yaw)), s = std::fabs(std::sin(p.yaw));
      e = {c * p.half.x + s * p.half.y, s * p.half.x + c * p.half.y, p.half.z};
      break;
    }
    case Shape::Sphere: e = {p.half.x, p.half.x, p.half.x}; break;
    case Shape::Cylinder: e = {p.half.x, p.half.x, p.half.z}; break;
    case Shape::Room: e = p.half; break;
  }
  e = e + Vec3{1e-9, 1e-9, 1e-9};
  *lo = p.center - e;
  *hi = p.center + e;
}

namespace {

// Slab test of a node's box (inv has no infinities, see safe_inverse, so no 0·∞ NaNs arise).
inline bool hit_aabb(const Vec3& lo, const Vec3& hi, const Vec3& o, const Vec3& inv, double tmin, double tmax) {
  double ax = (lo.x - o.x) * inv.x, bx = (hi.x - o.x) * inv.x;
  double ay = (lo.y - o.y) * inv.y, by = (hi.y - o.y) * inv.y;
  double az = (lo.z - o.z) * inv.z, bz = (hi.z - o.z) * inv.z;
  tmin = std::max(std::max(std::max(tmin, std::min(ax, bx)), std::min(ay, by)), std::min(az, bz));
  tmax = std::min(std::min(std::min(tmax, std::max(ax, bx)), std::max(ay, by)), std::max(az, bz));
  return tmin <= tmax;
}

}  // namespace

int Scene::add_material(const Material& m) {
  materials.push_back(m);
  return int(materials.size()) - 1;
}

int Scene::build(int begin, int end, std::vector<Vec3>& lo, std::vector<Vec3>& hi, std::vector<Vec3>& mid) {
  Node node;
  node.lo = {kInf, kInf, kInf};
  node.hi = {-kInf, -kInf, -kInf};
  Vec3 clo = node.lo, chi = node.hi;
  for (int i = begin; i < end; ++i) {
    int q = order_[i];
    node.lo = {std::min(node.lo.x, lo[q].x), std::min(node.lo.y, lo[q].y), std::min(node.lo.z, lo[q].z)};
    node.hi = {std::max(node.hi.x, hi[q].x), std::max(node.hi.y, hi[q].y), std::max(node.hi.z, hi[q].z)};
    clo = {std::min(clo.x, mid[q].x), std::min(clo.y, mid[q].y), std::min(clo.z, mid[q].z)};
    chi = {std::max(chi.x, mid[q].x), std::max(chi.y, mid[q].y), std::max(chi.z, mid[q].z)};
  }
  int index = int(nodes_.size());
  nodes_.push_back(node);
  if (end - begin <= 2) {
    nodes_[index].first = begin;
    nodes_[index].count = end - begin;
    return index;
  }
  Vec3 ext = chi - clo;
  int axis = ext.x >= ext.y && ext.x >= ext.z ? 0 : (ext.y >= ext.z ? 1 : 2);
  int m = (begin + end) / 2;
  std::nth_element(order_.begin() + begin, order_.begin() + m, order_.begin() + end, [&](int a, int b) {
    return mid[a][axis] < mid[b][axis] || (mid[a][axis] == mid[b][axis] && a < b);
  });
  int left = build(begin, m, lo, hi, mid);
  int right = build(m, end, lo, hi, mid);
  nodes_[index].left = left;
  nodes_[index].right = right;
  nodes_[index].axis = axis;
  return index;
}

void Scene::finalize() {
  if (materials.empty()) throw std::invalid_argument("synth scene: no materials");
  nodes_.clear();
  order_.clear();
  unbounded_.clear();
  std::vector<Vec3> lo(prims.size()), hi(prims.size()), mid(prims.size());
  for (size_t i = 0; i < prims.size(); ++i) {
    prims[i].cos_yaw = std::cos(prims[i].yaw);
    prims[i].sin_yaw = std::sin(prims[i].yaw);
    for (int f = 0; f < 6; ++f)
      if (prims[i].material[f] < 0 || prims[i].material[f] >= int(materials.size()))
        throw std::invalid_argument("synth scene: primitive " + std::to_string(i) + " has a bad material");
    if (prims[i].shape == Shape::Room) {
      unbounded_.push_back(int(i));
      continue;
    }
    primitive_bounds(prims[i], &lo[i], &hi[i]);
    mid[i] = (lo[i] + hi[i]) * 0.5;
    order_.push_back(int(i));
  }
  if (!order_.empty()) build(0, int(order_.size()), lo, hi, mid);
}

template <bool kAny>
bool Scene::traverse(Vec3 o, Vec3 d, double tmin, double tmax, Hit* hit) const {
  bool found = false;
  Hit h;
  for (int q : unbounded_) {
    if (hit_primitive(prims[q], o, d, tmin, tmax, &h)) {
      if (kAny) return true;
      found = true;
      tmax = h.t;
      *hit = h;
    }
  }
  if (nodes_.empty()) return found;
  auto safe_inverse = [](double x) { return 1.0 / (x != 0.0 ? x : 1e-300); };
  Vec3 inv{safe_inverse(d.x), safe_inverse(d.y), safe_inverse(d.z)};
  int stack[64];
  int sp = 0;
  stack[sp++] = 0;
  while (sp > 0) {
    const Node& n = nodes_[stack[--sp]];
    if (!hit_aabb(n.lo, n.hi, o, inv, tmin, tmax)) continue;
    if (n.count > 0) {
      for (int i = n.first; i < n.first + n.count; ++i) {
        if (hit_primitive(prims[order_[i]], o, d, tmin, tmax, &h)) {
          if (kAny) return true;
          found = true;
          tmax = h.t;
          *hit = h;
        }
      }
    } else {
      bool left_first = d[n.axis] >= 0;  // the left child holds the smaller centroids
      stack[sp++] = left_first ? n.right : n.left;
      stack[sp++] = left_first ? n.left : n.right;
    }
  }
  return found;
}

bool Scene::intersect(Vec3 o, Vec3 d, double tmin, double tmax, Hit* hit) const {
  return traverse<false>(o, d, tmin, tmax, hit);
}

bool Scene::occluded(Vec3 o, Vec3 d, double tmax) const {
  Hit h;
  return traverse<true>(o, d, 0.0, tmax, &h);
}

Vec3 Scene::radiance(Vec3 o, Vec3 d, Hit* hit_out) const {
  Hit h;
  if (!intersect(o, d, 1e-6, kInf, &h)) {
    if (hit_out) *hit_out = Hit{};
    double up = std::clamp(d.z / norm(d), 0.0, 1.0);
    return lerp(sky_horizon, sky_zenith, std::sqrt(up));
  }
  if (hit_out) *hit_out = h;
  Vec3 p = o + d * h.t;
  Vec3 n = h.normal;
  if (dot(n, d) > 0) n = -n;
  const Material& m = materials[h.material];
  Vec3 a = m.albedo(noise, p, n);
  Vec3 e = ambient * (0.75 + 0.25 * n.z);
  Vec3 ps = p + n * 1e-6;
  for (const PointLight& l : lights) {
    Vec3 v = l.position - p;
    double c = dot(n, v);
    if (c <= 0) continue;
    double d2 = dot(v, v);
    if (l.shadows && occluded(ps, l.position - ps, 1.0 - 1e-9)) continue;
    e = e + l.power * (c / std::sqrt(d2) / (1.0 + d2 / (l.radius * l.radius)));
  }
  if (sun) {
    double c = dot(n, sun_dir);
    if (c > 0 && !occluded(ps, sun_dir, kInf)) e = e + sun_power * c;
  }
  return mul(a, e);
}

}  // namespace mondi::synth
