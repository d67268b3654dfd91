#include "train/data/kitti_oxts.h"

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <cmath>
#include <numbers>

#include "engine/file_reader.h"

namespace mondi::data {
namespace {

constexpr double kEarthRadius = 6378137.0;  // m, as in the KITTI devkit

Mat4 from_eigen(const Eigen::Matrix4d& m) {
  Mat4 T{};
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j) T[std::size_t(4 * i + j)] = m(i, j);
  return T;
}

}  // namespace

OxtsPacket read_oxts(const std::string& path) {
  const std::vector<double> v = read_number_file(path, 64);
  if (v.size() < 6)
    throw FormatError(path, "an OXTS packet needs at least 6 numbers (lat lon alt roll pitch yaw), found " +
                                std::to_string(v.size()));
  OxtsPacket p{v[0], v[1], v[2], v[3], v[4], v[5]};
  if (!(std::abs(p.lat) < 89))
    throw FormatError(path, "latitude " + std::to_string(p.lat) + " is not in (-89, 89) degrees");
  if (!(std::abs(p.lon) <= 180))
    throw FormatError(path, "longitude " + std::to_string(p.lon) + " is not in [-180, 180] degrees");
  return p;
}

double mercator_scale(double lat0_deg) { return std::cos(lat0_deg * std::numbers::pi / 180.0); }

Mat4 oxts_pose(const OxtsPacket& p, double scale) {
  const double pi = std::numbers::pi;
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
  T(0, 3) = scale * kEarthRadius * p.lon * pi / 180.0;
  T(1, 3) = scale * kEarthRadius * std::log(std::tan((90.0 + p.lat) * pi / 360.0));
  T(2, 3) = p.alt;
  const Eigen::Matrix3d R = (Eigen::AngleAxisd(p.yaw, Eigen::Vector3d::UnitZ()) *
                             Eigen::AngleAxisd(p.pitch, Eigen::Vector3d::UnitY()) *
                             Eigen::AngleAxisd(p.roll, Eigen::Vector3d::UnitX()))
                                .toRotationMatrix();
  T.topLeftCorner<3, 3>() = R;
  return from_eigen(T);
}

Mat4 velo_to_velo(const Mat4& imu_to_world_i, const Mat4& imu_to_world_j, const Mat4& imu_to_velo) {
  return mat4_mul(mat4_mul(imu_to_velo, mat4_rigid_inverse(imu_to_world_i)),
                  mat4_mul(imu_to_world_j, mat4_rigid_inverse(imu_to_velo)));
}

}  // namespace mondi::data
