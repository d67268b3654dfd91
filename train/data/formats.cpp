#include <Eigen/Core>
#include <Eigen/Geometry>

#include "train/data/formats.h"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <unistd.h>
#include <vector>

#include "engine/file_reader.h"
#include "engine/file_writer.h"
#include "engine/image_file.h"
#include "engine/npy.h"
#include "engine/png.h"

namespace mondi::data {
namespace fs = std::filesystem;
namespace {

void check_image(const Tensor& t, const std::string& path) {
  if (t.rank() != 3 || t.dim(2) != 3)
    throw std::invalid_argument("write image " + path + ": expected [H][W][3], got " + shape_str(t.shape()));
}

Image8 to_image8(const Tensor& t) {
  Tensor d = t.to(DType::F64);
  Image8 img;
  img.H = int(t.dim(0)), img.W = int(t.dim(1)), img.C = 3;
  img.px.resize(std::size_t(t.numel()));
  const double* v = d.data<double>();
  for (std::size_t i = 0; i < img.px.size(); ++i) {
    double q = std::nearbyint(v[i]);
    img.px[i] = uint8_t(std::isnan(q) ? 0 : q < 0 ? 0 : q > 255 ? 255 : q);
  }
  return img;
}

std::vector<double> read_numbers(const std::string& path, std::size_t max_count) {
  return read_number_file(path, max_count);
}

void write_text_atomic(const std::string& path, const std::string& text) { write_file_atomic(path, text); }

std::string fmt(double x) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", x);
  return buf;
}

bool ends_with(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() && s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

void check_rigid(const Mat4& T, const std::string& path, const char* which) {
  if (std::abs(T[12]) > 1e-6 || std::abs(T[13]) > 1e-6 || std::abs(T[14]) > 1e-6 || std::abs(T[15] - 1) > 1e-6)
    throw std::runtime_error(path + ": " + which + " is not a rigid transform (last row must be 0 0 0 1)");
  for (double x : T)
    if (!std::isfinite(x)) throw std::runtime_error(path + ": " + which + " holds a non-finite value");
}

}  // namespace

ImageTriplet read_image_triplet(const std::string& path) {
  Tensor all = read_rgb_image(path);
  const int64_t H = all.dim(0), W3 = all.dim(1);
  if (W3 % 3 != 0)
    throw std::runtime_error(path + ": image triplet width " + std::to_string(W3) + " is not divisible by 3");
  const int64_t W = W3 / 3;
  ImageTriplet t;
  Tensor* out[3] = {&t.prev, &t.cur, &t.next};
  const float* src = all.data<float>();
  for (int k = 0; k < 3; ++k) {
    *out[k] = Tensor::empty({H, W, 3});
    float* dst = out[k]->data<float>();
    for (int64_t y = 0; y < H; ++y)
      for (int64_t x = 0; x < W * 3; ++x) dst[(y * W) * 3 + x] = src[(y * W3 + k * W) * 3 + x];
  }
  return t;
}

void write_image_triplet(const std::string& path, const Tensor& prev, const Tensor& cur, const Tensor& next) {
  check_image(cur, path);
  check_same_shape(prev, cur, ("image triplet " + path + " (t-1 vs t)").c_str());
  check_same_shape(next, cur, ("image triplet " + path + " (t+1 vs t)").c_str());
  const int64_t H = cur.dim(0), W = cur.dim(1);
  Tensor all = Tensor::empty({H, 3 * W, 3});
  const Tensor* in[3] = {&prev, &cur, &next};
  float* dst = all.data<float>();
  for (int k = 0; k < 3; ++k) {
    Tensor s = in[k]->to(DType::F32);
    const float* src = s.data<float>();
    for (int64_t y = 0; y < H; ++y)
      for (int64_t x = 0; x < W * 3; ++x) dst[(y * 3 * W + k * W) * 3 + x] = src[(y * W) * 3 + x];
  }
  write_png8(path, to_image8(all));
}

Tensor read_image(const std::string& path) { return read_rgb_image(path); }

void write_image(const std::string& path, const Tensor& image) {
  check_image(image, path);
  write_png8(path, to_image8(image));
}

Tensor read_depth(const std::string& path) { return read_depth_image(path, 256.0); }
void write_depth(const std::string& path, const Tensor& depth) { write_depth_png(path, depth, 256.0); }

Tensor read_validity(const std::string& path) {
  Tensor v;
  if (image_is_16bit(path)) {
    Image16 img = read_image16(path);
    v = Tensor::empty({img.H, img.W});
    float* o = v.data<float>();
    for (std::size_t i = 0; i < img.px.size(); ++i) o[i] = img.px[i] > 0 ? 1.0f : 0.0f;
  } else {
    Image8 img = read_image8(path, 1);
    v = Tensor::empty({img.H, img.W});
    float* o = v.data<float>();
    for (std::size_t i = 0; i < img.px.size(); ++i) o[i] = img.px[i] > 0 ? 1.0f : 0.0f;
  }
  return v;
}

void write_validity(const std::string& path, const Tensor& validity) {
  if (validity.rank() != 2) throw std::invalid_argument("write validity " + path + ": expected [H][W]");
  Tensor v = validity.to(DType::F64);
  Image16 img;
  img.H = int(v.dim(0)), img.W = int(v.dim(1));
  img.px.resize(std::size_t(v.numel()));
  const double* z = v.data<double>();
  for (std::size_t i = 0; i < img.px.size(); ++i) img.px[i] = z[i] > 0 ? 256 : 0;
  write_png16(path, img);
}

Tensor validity_from_depth(const Tensor& depth) {
  Tensor d = depth.to(DType::F32);
  Tensor v = Tensor::empty(depth.shape());
  const float* z = d.data<float>();
  float* o = v.data<float>();
  for (int64_t i = 0; i < d.numel(); ++i) o[i] = z[i] > 0 ? 1.0f : 0.0f;
  return v;
}

Mat3 read_intrinsics(const std::string& path) {
  std::vector<double> v;
  if (ends_with(path, ".npy")) {
    Tensor t = load_npy(path, DType::F64);
    v = t.to_vector();
  } else {
    v = read_numbers(path, 9);
  }
  if (v.size() != 9)
    throw std::runtime_error(path + ": intrinsics must hold 9 numbers (3x3), found " + std::to_string(v.size()));
  Mat3 K;
  for (int i = 0; i < 9; ++i) K[i] = v[i];
  check_pinhole(K, path);
  return K;
}

void check_pinhole(const Mat3& K, const std::string& what) {
  for (double x : K)
    if (!std::isfinite(x)) throw std::runtime_error(what + ": intrinsics hold a non-finite value");
  if (!(K[0] > 0) || !(K[4] > 0))
    throw std::runtime_error(what + ": intrinsics have a non-positive focal length (fx=" + fmt(K[0]) +
                             ", fy=" + fmt(K[4]) + ")");
  // Upper triangular with K[2][2] = 1, so det K = fx·fy > 0; anything else is singular or not a K.
  if (K[3] != 0 || K[6] != 0 || K[7] != 0 || K[8] != 1)
    throw std::runtime_error(what + ": intrinsics must be [[fx, s, cx], [0, fy, cy], [0, 0, 1]] (found rows 2-3: " +
                             fmt(K[3]) + " " + fmt(K[4]) + " " + fmt(K[5]) + " / " + fmt(K[6]) + " " + fmt(K[7]) + " " +
                             fmt(K[8]) + ")");
}

void write_intrinsics_npy(const std::string& path, const Mat3& K) {
  std::vector<float> v(K.begin(), K.end());
  save_npy(path, Tensor::from({3, 3}, v));
}

void write_intrinsics_txt(const std::string& path, const Mat3& K) {
  std::string s;
  for (int r = 0; r < 3; ++r) s += fmt(K[3 * r]) + " " + fmt(K[3 * r + 1]) + " " + fmt(K[3 * r + 2]) + "\n";
  write_text_atomic(path, s);
}

std::array<double, 2> read_focal_baseline(const std::string& path) {
  Tensor t = load_npy(path, DType::F64);
  if (t.numel() != 2)
    throw std::runtime_error(path + ": focal length-baseline file must hold 2 values, found " +
                             std::to_string(t.numel()));
  return {t.data<double>()[0], t.data<double>()[1]};
}

void write_focal_baseline(const std::string& path, const std::array<double, 2>& fb) {
  save_npy(path, Tensor::from({2}, std::vector<float>{float(fb[0]), float(fb[1])}));
}

RelativePoses read_pose_file(const std::string& path) {
  std::vector<double> v = read_numbers(path, 32);
  if (v.size() != 32)
    throw std::runtime_error(path + ": pose file must hold two 4x4 matrices (32 numbers), found " +
                             std::to_string(v.size()));
  RelativePoses p;
  for (int i = 0; i < 16; ++i) p.to_prev[i] = v[i], p.to_next[i] = v[16 + i];
  check_rigid(p.to_prev, path, "T_{t->t-1}");
  check_rigid(p.to_next, path, "T_{t->t+1}");
  return p;
}

void write_pose_file(const std::string& path, const RelativePoses& poses) {
  std::string s;
  for (const Mat4* T : {&poses.to_prev, &poses.to_next}) {
    for (int r = 0; r < 4; ++r)
      s += fmt((*T)[4 * r]) + " " + fmt((*T)[4 * r + 1]) + " " + fmt((*T)[4 * r + 2]) + " " + fmt((*T)[4 * r + 3]) + "\n";
    if (T == &poses.to_prev) s += "\n";
  }
  write_text_atomic(path, s);
}

Mat4 mat4_identity() { return {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1}; }

namespace {
using RowMat4 = Eigen::Matrix<double, 4, 4, Eigen::RowMajor>;
}  // namespace

Mat4 mat4_mul(const Mat4& a, const Mat4& b) {
  Mat4 c;
  Eigen::Map<RowMat4>(c.data()) = Eigen::Map<const RowMat4>(a.data()) * Eigen::Map<const RowMat4>(b.data());
  return c;
}

Mat4 mat4_rigid_inverse(const Mat4& T) {
  Eigen::Isometry3d iso;
  iso.matrix() = Eigen::Map<const RowMat4>(T.data());
  Mat4 r;
  Eigen::Map<RowMat4>(r.data()) = iso.inverse(Eigen::Isometry).matrix();
  return r;
}

}  // namespace mondi::data
