#pragma once
// KITTI calibration files (docs/import-lidar.md): text lines "key: n1 n2 ...", as written by the raw-data
// recordings (calib_cam_to_cam.txt, calib_velo_to_cam.txt, calib_imu_to_velo.txt) and by the object
// benchmark (calib/NNNNNN.txt). Keys are read on demand, so lines this project does not use (calib_time,
// corner_dist, ...) may hold anything. Every error names the file and the key.
//
// Projection of a Velodyne point X (homogeneous, metres) into rectified camera c:
//   [u', v', w]^T = P_rect_0c · R_rect_00 · [R|T]_velo_to_cam · X,   pixel = (u'/w, v'/w), depth = w.
// P's third row is [0 0 1 t_z], so w is the z of X in camera c's rectified frame.
#include <array>
#include <cstddef>
#include <map>
#include <string>
#include <vector>

#include "train/data/formats.h"

namespace mondi::data {

using Mat34 = std::array<double, 12>;  // row-major 3x4

// One calibration file's "key: values" lines.
class KittiCalibFile {
 public:
  // Reads at most 1 MiB; a line without ':' (other than a blank line) or a repeated key is an error.
  static KittiCalibFile read(const std::string& path);
  const std::string& path() const { return path_; }
  bool has(const std::string& key) const { return values_.count(key) != 0; }
  // Exactly `count` finite numbers under `key`; throws "<file>: key '<key>' ..." otherwise.
  std::vector<double> numbers(const std::string& key, std::size_t count) const;

 private:
  std::string path_;
  std::map<std::string, std::string> values_;
};

struct LidarCalibration {
  Mat34 P{};              // P_rect_0c (raw) / Pc (object)
  Mat3 R_rect{};          // R_rect_00 (raw) / R0_rect (object)
  Mat34 velo_to_cam{};    // [R|T]
  int width = 0, height = 0;  // S_rect_0c when the file has it (raw), else 0 = unknown
  Mat3 K() const;             // P[:3, :3]
  Mat34 velo_to_image() const;  // P · R_rect · [R|T]
};

// camera: 2 or 3. Rotations (R_rect, R) must be orthonormal to 1e-3 and right-handed.
LidarCalibration read_raw_calibration(const std::string& cam_to_cam, const std::string& velo_to_cam, int camera);
LidarCalibration read_object_calibration(const std::string& calib, int camera);
// calib_imu_to_velo.txt (R, T): X_velo = R X_imu + T.
Mat4 read_imu_to_velo(const std::string& path);

Mat34 mat34_mul(const Mat34& a, const Mat4& b);  // a · b (b rigid 4x4)

}  // namespace mondi::data
