#pragma once
// OXTS GPS/IMU packets of the KITTI raw recordings (<drive>_sync/oxts/data/NNNNNNNNNN.txt) and the IMU
// poses the KITTI devkit derives from them (docs/import-lidar.md):
//   s  = cos(lat_0 · π/180)                                  Mercator scale of the drive's first frame
//   t  = (s · r · lon · π/180,  s · r · ln tan((90 + lat) · π/360),  alt),   r = 6378137 m
//   R  = Rz(yaw) · Ry(pitch) · Rx(roll)
//   T_imu→world = [R t; 0 1]
// Scan j seen from frame i (Velodyne coordinates, V = T_velo←imu from calib_imu_to_velo.txt):
//   X_i = V · T_i^-1 · T_j · V^-1 · X_j
#include <string>

#include "train/data/formats.h"

namespace mondi::data {

struct OxtsPacket {
  double lat = 0, lon = 0, alt = 0;      // degrees, degrees, metres
  double roll = 0, pitch = 0, yaw = 0;   // radians
};

// The first six of the line's numbers (a packet has 30; at least 6 are required); |lat| < 89°.
OxtsPacket read_oxts(const std::string& path);
double mercator_scale(double lat0_deg);
Mat4 oxts_pose(const OxtsPacket& p, double scale);  // T_imu→world
// T_velo_i←velo_j = V · T_i^-1 · T_j · V^-1.
Mat4 velo_to_velo(const Mat4& imu_to_world_i, const Mat4& imu_to_world_j, const Mat4& imu_to_velo);

}  // namespace mondi::data
