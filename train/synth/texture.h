#pragma once
// Procedural solid textures: the albedo of a surface point is a pure function of its world
// position (and normal), so a point looks the same from every viewpoint.
#include <cstdint>
#include <vector>

#include "engine/rng.h"
#include "train/synth/geometry.h"

namespace mondi::synth {

// Lattice values for value noise, drawn once per scene from the counter-based RNG.
class NoiseTable {
 public:
  NoiseTable() = default;
  explicit NoiseTable(const Rng& rng);
  // Trilinear value noise with smoothstep weights, in [0, 1].
  double value(Vec3 p) const;
  // Σ_o 2^-o · value(2^o p) over `octaves`, normalised to [0, 1].
  double fbm(Vec3 p, int octaves) const;

 private:
  static constexpr int kSize = 4096;
  double lattice(int64_t i, int64_t j, int64_t k) const;
  std::vector<float> v_;
};

enum class Pattern {
  Flat,     // albedo c1: a deliberately textureless surface
  Noise,    // mix(c1, c2, fbm(freq·p))
  Checker,  // tiles of size 1/freq with grout-free alternating c1/c2, modulated by fine noise
  Stripes,  // mix(c1, c2, ½ + ½ sin(2π freq (p·axis) + warp·fbm))
  Rings,    // wood-like rings around `axis` through `offset`
  Tiles,    // c1 tiles with c2 grout lines of width `width`/freq, in the plane of the surface
  Windows,  // c2 windows on a c1 facade: c2 where every in-plane coordinate is inside its cell's margin `width`
};

struct Material {
  Pattern pattern = Pattern::Flat;
  Vec3 c1{0.7, 0.7, 0.7}, c2{0.3, 0.3, 0.3};
  double freq = 1.0;   // cycles per metre
  int octaves = 1;
  Vec3 axis{1, 0, 0};  // unit, for Stripes / Rings
  Vec3 offset;         // shifts the texture in space
  double warp = 0.0;   // noise amplitude that perturbs stripes/rings/tiles
  double width = 0.08; // grout width (fraction of a tile)
  double grain = 0.0;  // amplitude of an extra fine noise (multiplicative, 0 = none)

  Vec3 albedo(const NoiseTable& noise, Vec3 p, Vec3 n) const;
};

// A random material of the given style drawn from `rng` (indices base, base+1, ...).
enum class MaterialStyle { Wall, Floor, Ceiling, Object, Plain, Facade, Road, Car, Foliage };
Material random_material(const Rng& rng, uint64_t base, MaterialStyle style);

}  // namespace mondi::synth
