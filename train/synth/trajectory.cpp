#include "train/synth/trajectory.h"

#include <cmath>

namespace mondi::synth {
namespace {

double angle(double base, double rate, const std::vector<Wave>& waves, double t) {
  double a = base + rate * t;
  for (const Wave& w : waves) a += w.amplitude.x * std::sin(w.omega * t + w.phase);
  return a;
}

Vec3 sum_waves(Vec3 p, const std::vector<Wave>& waves, double t) {
  for (const Wave& w : waves) p = p + w.amplitude * std::sin(w.omega * t + w.phase);
  return p;
}

}  // namespace

Vec3 Trajectory::position(double t) const { return sum_waves(origin + velocity * t, position_waves, t); }
Vec3 Trajectory::target(double t) const { return sum_waves(target_origin, target_waves, t); }

double Trajectory::yaw(double t) const {
  if (!look_at) return angle(yaw0, yaw_rate, yaw_waves, t);
  Vec3 g = target(t) - position(t);
  return angle(std::atan2(g.y, g.x), 0.0, yaw_waves, t);
}
double Trajectory::pitch(double t) const {
  if (!look_at) return angle(pitch0, 0.0, pitch_waves, t);
  Vec3 g = target(t) - position(t);
  return angle(std::atan2(g.z, std::hypot(g.x, g.y)), 0.0, pitch_waves, t);
}
double Trajectory::roll(double t) const { return angle(roll0, 0.0, roll_waves, t); }

Rigid Trajectory::camera_to_world(double t) const {
  return {camera_rotation(yaw(t), pitch(t), roll(t)), position(t)};
}

}  // namespace mondi::synth
