#include "train/data/kitti_calibration.h"

#include <cerrno>
#include <cmath>
#include <cstdlib>

#include "engine/file_reader.h"

namespace mondi::data {
namespace {

bool is_blank(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f'; }

std::string trim(const std::string& s) {
  std::size_t b = 0, e = s.size();
  while (b < e && is_blank(s[b])) ++b;
  while (e > b && is_blank(s[e - 1])) --e;
  return s.substr(b, e - b);
}

// Throws unless R^T R = I (to 1e-3) and det R > 0.
void check_rotation(const Mat3& R, const std::string& file, const std::string& key) {
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) {
      double dot = 0;
      for (int k = 0; k < 3; ++k) dot += R[std::size_t(3 * k + i)] * R[std::size_t(3 * k + j)];
      if (std::abs(dot - (i == j ? 1.0 : 0.0)) > 1e-3)
        throw FormatError(file, "key '" + key + "' is not a rotation matrix (R^T R differs from I by " +
                                    std::to_string(std::abs(dot - (i == j ? 1.0 : 0.0))) + ")");
    }
  const double det = R[0] * (R[4] * R[8] - R[5] * R[7]) - R[1] * (R[3] * R[8] - R[5] * R[6]) +
                     R[2] * (R[3] * R[7] - R[4] * R[6]);
  if (!(det > 0)) throw FormatError(file, "key '" + key + "' is a reflection (det < 0), not a rotation");
}

Mat3 mat3_of(const std::vector<double>& v) {
  Mat3 m{};
  for (std::size_t i = 0; i < 9; ++i) m[i] = v[i];
  return m;
}

Mat34 mat34_of(const std::vector<double>& v) {
  Mat34 m{};
  for (std::size_t i = 0; i < 12; ++i) m[i] = v[i];
  return m;
}

// [R|T] from a 3x3 rotation and a translation.
Mat34 rigid34(const Mat3& R, const std::vector<double>& T) {
  Mat34 m{};
  for (std::size_t i = 0; i < 3; ++i) {
    for (std::size_t j = 0; j < 3; ++j) m[4 * i + j] = R[3 * i + j];
    m[4 * i + 3] = T[i];
  }
  return m;
}

Mat3 rotation_of(const Mat34& m) {
  Mat3 R{};
  for (std::size_t i = 0; i < 3; ++i)
    for (std::size_t j = 0; j < 3; ++j) R[3 * i + j] = m[4 * i + j];
  return R;
}

void check_camera(int camera) {
  if (camera != 2 && camera != 3)
    throw std::runtime_error("camera must be 2 or 3 (got " + std::to_string(camera) + ")");
}

}  // namespace

KittiCalibFile KittiCalibFile::read(const std::string& path) {
  KittiCalibFile c;
  c.path_ = path;
  const std::string text = read_file_bytes(path, 1u << 20, "calibration");
  std::size_t start = 0;
  for (int line_no = 1; start < text.size(); ++line_no) {
    std::size_t end = text.find('\n', start);
    if (end == std::string::npos) end = text.size();
    const std::string line = trim(text.substr(start, end - start));
    start = end + 1;
    if (line.empty()) continue;
    const std::size_t colon = line.find(':');
    if (colon == std::string::npos)
      throw FormatError(path, "line " + std::to_string(line_no) + ": expected 'key: values', found '" +
                                  line.substr(0, 40) + "'");
    const std::string key = trim(line.substr(0, colon));
    if (key.empty()) throw FormatError(path, "line " + std::to_string(line_no) + ": empty key");
    if (!c.values_.emplace(key, line.substr(colon + 1)).second)
      throw FormatError(path, "line " + std::to_string(line_no) + ": key '" + key + "' appears twice");
  }
  return c;
}

std::vector<double> KittiCalibFile::numbers(const std::string& key, std::size_t count) const {
  auto it = values_.find(key);
  if (it == values_.end()) throw FormatError(path_, "missing key '" + key + "'");
  const std::string& s = it->second;
  std::vector<double> v;
  std::size_t i = 0;
  while (i < s.size()) {
    while (i < s.size() && is_blank(s[i])) ++i;
    if (i == s.size()) break;
    std::size_t j = i;
    while (j < s.size() && !is_blank(s[j])) ++j;
    const std::string tok = s.substr(i, j - i);
    i = j;
    char* end = nullptr;
    errno = 0;
    const double x = std::strtod(tok.c_str(), &end);
    if (tok.size() > 64 || end != tok.c_str() + tok.size() || tok.find('\0') != std::string::npos)
      throw FormatError(path_, "key '" + key + "': not a number '" + tok.substr(0, 40) + "'");
    if (!std::isfinite(x)) throw FormatError(path_, "key '" + key + "': non-finite number '" + tok + "'");
    if (v.size() > count) break;  // the count check below reports it
    v.push_back(x);
  }
  if (v.size() != count)
    throw FormatError(path_, "key '" + key + "' has " + (v.size() > count ? "more than " + std::to_string(count)
                                                                          : std::to_string(v.size())) +
                                 " numbers, expected " + std::to_string(count));
  return v;
}

Mat3 LidarCalibration::K() const { return {P[0], P[1], P[2], P[4], P[5], P[6], P[8], P[9], P[10]}; }

Mat34 LidarCalibration::velo_to_image() const {
  // P · [R_rect 0; 0 1] · [R|T; 0 0 0 1]
  Mat4 rect = mat4_identity(), tr = mat4_identity();
  for (std::size_t i = 0; i < 3; ++i)
    for (std::size_t j = 0; j < 4; ++j) {
      if (j < 3) rect[4 * i + j] = R_rect[3 * i + j];
      tr[4 * i + j] = velo_to_cam[4 * i + j];
    }
  return mat34_mul(P, mat4_mul(rect, tr));
}

Mat34 mat34_mul(const Mat34& a, const Mat4& b) {
  Mat34 m{};
  for (std::size_t i = 0; i < 3; ++i)
    for (std::size_t j = 0; j < 4; ++j) {
      double s = 0;
      for (std::size_t k = 0; k < 4; ++k) s += a[4 * i + k] * b[4 * k + j];
      m[4 * i + j] = s;
    }
  return m;
}

LidarCalibration read_raw_calibration(const std::string& cam_to_cam, const std::string& velo_to_cam, int camera) {
  check_camera(camera);
  const std::string c = std::to_string(camera), p_key = std::string("P_rect_0") + c, s_key = std::string("S_rect_0") + c;
  const KittiCalibFile cc = KittiCalibFile::read(cam_to_cam), vc = KittiCalibFile::read(velo_to_cam);
  LidarCalibration cal;
  cal.P = mat34_of(cc.numbers(p_key, 12));
  cal.R_rect = mat3_of(cc.numbers("R_rect_00", 9));
  check_rotation(cal.R_rect, cam_to_cam, "R_rect_00");
  const Mat3 R = mat3_of(vc.numbers("R", 9));
  check_rotation(R, velo_to_cam, "R");
  cal.velo_to_cam = rigid34(R, vc.numbers("T", 3));
  if (cc.has(s_key)) {
    const auto s = cc.numbers(s_key, 2);
    for (double x : s)
      if (!(x >= 1 && x <= 16384 && x == std::floor(x)))
        throw FormatError(cam_to_cam, "key '" + s_key + "': image size must be whole numbers in [1, 16384]");
    cal.width = int(s[0]);
    cal.height = int(s[1]);
  }
  check_pinhole(cal.K(), cam_to_cam + " key '" + p_key + "'");
  return cal;
}

LidarCalibration read_object_calibration(const std::string& calib, int camera) {
  check_camera(camera);
  const KittiCalibFile f = KittiCalibFile::read(calib);
  const std::string p_key = std::string("P") + std::to_string(camera);
  LidarCalibration cal;
  cal.P = mat34_of(f.numbers(p_key, 12));
  cal.R_rect = mat3_of(f.numbers("R0_rect", 9));
  check_rotation(cal.R_rect, calib, "R0_rect");
  cal.velo_to_cam = mat34_of(f.numbers("Tr_velo_to_cam", 12));
  check_rotation(rotation_of(cal.velo_to_cam), calib, "Tr_velo_to_cam");
  check_pinhole(cal.K(), calib + " key '" + p_key + "'");
  return cal;
}

Mat4 read_imu_to_velo(const std::string& path) {
  const KittiCalibFile f = KittiCalibFile::read(path);
  const Mat3 R = mat3_of(f.numbers("R", 9));
  check_rotation(R, path, "R");
  const Mat34 m = rigid34(R, f.numbers("T", 3));
  Mat4 T = mat4_identity();
  for (std::size_t i = 0; i < 12; ++i) T[i] = m[i];
  return T;
}

}  // namespace mondi::data
