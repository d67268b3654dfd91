#pragma once
// Small 3-D types for the synthetic scene generator: vectors, 3x3 matrices and rigid transforms
// x' = R x + t. Conventions: world z is up; a camera frame has x right, y down, z forward (OpenCV),
// so a pixel (u, v) sees the ray X(s) = s · K⁻¹ [u, v, 1]ᵀ whose parameter s is the z-depth.
#include <cmath>

namespace mondi::synth {

struct Vec3 {
  double x = 0, y = 0, z = 0;
  double operator[](int i) const { return i == 0 ? x : (i == 1 ? y : z); }
};
inline Vec3 operator+(Vec3 a, Vec3 b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
inline Vec3 operator-(Vec3 a, Vec3 b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
inline Vec3 operator-(Vec3 a) { return {-a.x, -a.y, -a.z}; }
inline Vec3 operator*(Vec3 a, double s) { return {a.x * s, a.y * s, a.z * s}; }
inline Vec3 operator*(double s, Vec3 a) { return a * s; }
inline Vec3 mul(Vec3 a, Vec3 b) { return {a.x * b.x, a.y * b.y, a.z * b.z}; }
inline double dot(Vec3 a, Vec3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
inline Vec3 cross(Vec3 a, Vec3 b) { return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x}; }
inline double norm(Vec3 a) { return std::sqrt(dot(a, a)); }
inline Vec3 normalized(Vec3 a) { return a * (1.0 / norm(a)); }
inline Vec3 lerp(Vec3 a, Vec3 b, double w) { return a + (b - a) * w; }

struct Mat3 {
  double m[3][3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  Vec3 operator*(Vec3 v) const {
    return {m[0][0] * v.x + m[0][1] * v.y + m[0][2] * v.z, m[1][0] * v.x + m[1][1] * v.y + m[1][2] * v.z,
            m[2][0] * v.x + m[2][1] * v.y + m[2][2] * v.z};
  }
  Mat3 operator*(const Mat3& b) const {
    Mat3 r;
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) r.m[i][j] = m[i][0] * b.m[0][j] + m[i][1] * b.m[1][j] + m[i][2] * b.m[2][j];
    return r;
  }
  Mat3 transposed() const {
    Mat3 r;
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) r.m[i][j] = m[j][i];
    return r;
  }
  static Mat3 from_columns(Vec3 a, Vec3 b, Vec3 c) {
    Mat3 r;
    for (int i = 0; i < 3; ++i) {
      r.m[i][0] = a[i];
      r.m[i][1] = b[i];
      r.m[i][2] = c[i];
    }
    return r;
  }
};

// x ↦ R x + t.
struct Rigid {
  Mat3 R;
  Vec3 t;
  Vec3 apply(Vec3 p) const { return R * p + t; }
  Rigid inverse() const {
    Mat3 Rt = R.transposed();
    return {Rt, -(Rt * t)};
  }
  Rigid operator*(const Rigid& b) const { return {R * b.R, R * b.t + t}; }  // (this ∘ b)
};

// Camera-to-world rotation of a camera heading `yaw` (about world z, 0 = looking along +x),
// tilted up by `pitch` and rolled by `roll` about its optical axis (radians). Columns are the
// camera's right, down and forward axes in world coordinates.
inline Mat3 camera_rotation(double yaw, double pitch, double roll) {
  Vec3 f{std::cos(pitch) * std::cos(yaw), std::cos(pitch) * std::sin(yaw), std::sin(pitch)};
  Vec3 r0{std::sin(yaw), -std::cos(yaw), 0.0};
  Vec3 d0 = cross(f, r0);
  Vec3 r = r0 * std::cos(roll) + d0 * std::sin(roll);
  Vec3 d = d0 * std::cos(roll) - r0 * std::sin(roll);
  return Mat3::from_columns(r, d, f);
}

}  // namespace mondi::synth
