#pragma once
// A procedural scene: analytic primitives (boxes rotated about the vertical, spheres, vertical
// cylinders, and a room seen from inside), procedural materials and fixed world-space lights.
// Shading is Lambertian with hard shadows, so the colour of a surface point depends only on the
// point, its normal and the lights, never on the viewpoint:
//   L(p) = a(p) ⊙ ( A·(¾ + ¼ n_z) + Σ_i E_i · max(0, n·l̂_i) · V_i(p) / (1 + |l_i|²/r_i²) + E_sun · max(0, n·s) · V_sun(p) )
// with albedo a, ambient A, point lights at distance |l_i| (falloff radius r_i), visibility V ∈ {0, 1}.
#include <cstdint>
#include <vector>

#include "train/synth/geometry.h"
#include "train/synth/texture.h"

namespace mondi::synth {

enum class Shape { Box, Sphere, Cylinder, Room };

struct Primitive {
  Shape shape = Shape::Box;
  Vec3 center;
  Vec3 half{0.5, 0.5, 0.5};  // Box/Room: half extents in the local frame; Sphere: radius in x;
                             // Cylinder: radius in x, half height in z (axis is world z)
  double yaw = 0;            // Box: rotation about world z
  double cos_yaw = 1, sin_yaw = 0;  // set by Scene::finalize()
  int material[6] = {0, 0, 0, 0, 0, 0};  // per face: -x, +x, -y, +y, -z, +z (Sphere/Cylinder side: [0], caps: [4]/[5])
};

// Axis-aligned bounds of a primitive in world coordinates.
void primitive_bounds(const Primitive& p, Vec3* lo, Vec3* hi);

struct PointLight {
  Vec3 position;
  Vec3 power{1, 1, 1};
  double radius = 3.0;
  bool shadows = true;
};

struct Hit {
  double t = 0;  // ray parameter (the z-depth for camera rays built as in geometry.h)
  Vec3 normal;   // unit, facing the ray origin's side
  int material = 0;
};

class Scene {
 public:
  std::vector<Primitive> prims;
  std::vector<Material> materials;
  NoiseTable noise;
  std::vector<PointLight> lights;
  Vec3 ambient{0.25, 0.25, 0.25};
  bool sun = false;
  Vec3 sun_dir{0, 0, 1};  // unit, towards the sun
  Vec3 sun_power{1, 1, 1};
  Vec3 sky_zenith{0.35, 0.55, 0.9}, sky_horizon{0.8, 0.87, 0.95};

  int add_material(const Material& m);
  void add(const Primitive& p) { prims.push_back(p); }
  // Builds the bounding-volume hierarchy; call after the last add() and before any query.
  void finalize();

  // Nearest hit with t in (tmin, tmax) along o + t d (d need not be unit).
  bool intersect(Vec3 o, Vec3 d, double tmin, double tmax, Hit* hit) const;
  bool occluded(Vec3 o, Vec3 d, double tmax) const;
  // Linear radiance along the ray; *hit_out (optional) receives the hit, t = 0 when the ray escapes.
  Vec3 radiance(Vec3 o, Vec3 d, Hit* hit_out = nullptr) const;

 private:
  struct Node {
    Vec3 lo, hi;
    int first = 0, count = 0;  // leaf: primitives order_[first, first + count)
    int left = -1, right = -1, axis = 0;  // inner node (count == 0), split along `axis`
  };
  int build(int begin, int end, std::vector<Vec3>& lo, std::vector<Vec3>& hi, std::vector<Vec3>& mid);
  template <bool kAny>
  bool traverse(Vec3 o, Vec3 d, double tmin, double tmax, Hit* hit) const;
  std::vector<Node> nodes_;
  std::vector<int> order_;      // finite primitives in BVH order
  std::vector<int> unbounded_;  // rooms: tested for every ray
};

}  // namespace mondi::synth
