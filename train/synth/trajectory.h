#pragma once
// Smooth camera trajectories: position and heading are a drift plus a sum of sinusoids of time,
//   c(t) = c₀ + v t + Σ_k a_k sin(ω_k t + φ_k),   yaw(t) = ψ₀ + ψ̇ t + Σ_k α_k sin(ω'_k t + φ'_k),
// likewise pitch and roll; the pose is camera-to-world with the rotation of camera_rotation().
// With `look_at`, heading and pitch instead point at a moving target g(t) = g₀ + Σ_k b_k sin(…)
// (plus the yaw/pitch waves as hand-held wobble).
// Relative poses between times follow: T_{t→τ} = P(τ)⁻¹ ∘ P(t) maps points of camera t into camera τ.
#include <vector>

#include "train/synth/geometry.h"

namespace mondi::synth {

struct Wave {
  Vec3 amplitude;  // for angles only .x is used (radians)
  double omega = 0, phase = 0;
};

struct Trajectory {
  Vec3 origin, velocity;
  double yaw0 = 0, yaw_rate = 0, pitch0 = 0, roll0 = 0;
  std::vector<Wave> position_waves, yaw_waves, pitch_waves, roll_waves;
  bool look_at = false;
  Vec3 target_origin;
  std::vector<Wave> target_waves;

  Vec3 target(double t) const;

  Vec3 position(double t) const;
  double yaw(double t) const;
  double pitch(double t) const;
  double roll(double t) const;
  Rigid camera_to_world(double t) const;
};

// T_{a→b}: maps a point in the frame of camera a into the frame of camera b (both camera-to-world).
inline Rigid relative_pose(const Rigid& cam_a_to_world, const Rigid& cam_b_to_world) {
  return cam_b_to_world.inverse() * cam_a_to_world;
}

}  // namespace mondi::synth
