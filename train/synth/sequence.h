#pragma once
// A synthetic sequence: one static scene and one smooth camera trajectory through it. Sample k of
// the sequence is taken at time t_k = first_time + k · spacing, its temporal neighbours at t_k ± delta.
#include <cstdint>

#include "engine/rng.h"
#include "train/synth/scene.h"
#include "train/synth/trajectory.h"

namespace mondi::synth {

struct Sequence {
  Scene scene;
  Trajectory trajectory;
  double first_time = 0, spacing = 1, delta = 0.1;
  double time(int k) const { return first_time + k * spacing; }
};

// Sequential draws from a counter-based stream (the i-th call reads counter i).
class Draw {
 public:
  explicit Draw(const Rng& rng) : rng_(rng) {}
  double uniform(double lo, double hi) { return rng_.uniform(next_++, lo, hi); }
  bool chance(double p) { return rng_.uniform(next_++) < p; }
  int below(int n) { return int(rng_.below(next_++, uint64_t(n))); }
  double sign() { return chance(0.5) ? 1.0 : -1.0; }
  Material material(MaterialStyle style) {
    uint64_t base = next_;
    next_ += 64;
    return random_material(rng_, base, style);
  }
  const Rng& rng() const { return rng_; }

 private:
  Rng rng_;
  uint64_t next_ = 0;
};

// Indoor room (VOID-like: 0.2–8 m depths, a hand-held camera moving a few cm and a few degrees
// between t and t ± δ, δ = 1/3 s) with samples for `n_samples` indices.
Sequence make_room(const Rng& rng, int n_samples);
// Street (KITTI-like: a car-mounted camera 1.65 m above the road moving ≈1 m per δ = 0.1 s).
Sequence make_street(const Rng& rng, int n_samples);

}  // namespace mondi::synth
