#include <doctest/doctest.h>
#include <omp.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <sstream>
#include <string>
#include <vector>

#include "engine/npy.h"
#include "engine/png.h"
#include "train/data/path_list.h"
#include "train/synth/write_dataset.h"

using namespace mondi;
using namespace mondi::synth;
namespace fs = std::filesystem;

namespace {

SynthOptions small_void(uint64_t seed = 7) {
  SynthOptions o;
  o.seed = seed;
  o.mode = SynthMode::Void;
  o.height = 60;
  o.width = 80;
  o.n_points = {24, 60};
  o.samples_per_sequence = 4;
  return resolve(o);
}

SynthOptions small_kitti(uint64_t seed = 7) {
  SynthOptions o;
  o.seed = seed;
  o.mode = SynthMode::Kitti;
  o.height = 64;
  o.width = 208;
  o.samples_per_sequence = 4;
  return resolve(o);
}

double bilinear(const Frame& f, double u, double v, int c) {
  int u0 = int(std::floor(u)), v0 = int(std::floor(v));
  double a = u - u0, b = v - v0;
  auto px = [&](int x, int y) { return double(f.rgb[(size_t(y) * f.width + x) * 3 + c]); };
  return (1 - a) * (1 - b) * px(u0, v0) + a * (1 - b) * px(u0 + 1, v0) + (1 - a) * b * px(u0, v0 + 1) +
         a * b * px(u0 + 1, v0 + 1);
}

struct WarpStats {
  double median = 0, mean = 0;
  size_t used = 0;
};

// Reprojects every pixel of `target` (depth z, intrinsics K) into `source` with T (target → source
// camera) and compares the colours (8-bit units). Pixels that leave the image or whose four bilinear
// neighbours in `source` disagree with the projected depth by more than 2 % (occlusions, depth edges)
// are skipped.
WarpStats warp_error(const Frame& target, const Frame& source, const Intrinsics& K, const Rigid& T) {
  std::vector<double> err;
  const int H = target.height, W = target.width;
  for (int v = 0; v < H; ++v)
    for (int u = 0; u < W; ++u) {
      double z = target.depth[size_t(v) * W + u];
      if (!(z > 0)) continue;
      Vec3 X{(u - K.cx) / K.fx * z, (v - K.cy) / K.fy * z, z};
      Vec3 Y = T.apply(X);
      if (!(Y.z > 0)) continue;
      double us = K.fx * Y.x / Y.z + K.cx, vs = K.fy * Y.y / Y.z + K.cy;
      if (!(us >= 0 && us < W - 1 && vs >= 0 && vs < H - 1)) continue;
      int u0 = int(us), v0 = int(vs);
      bool visible = true;
      for (int dy = 0; dy <= 1; ++dy)
        for (int dx = 0; dx <= 1; ++dx) {
          double zs = source.depth[size_t(v0 + dy) * W + u0 + dx];
          if (!(std::fabs(zs - Y.z) < 0.02 * Y.z)) visible = false;
        }
      if (!visible) continue;
      double e = 0;
      for (int c = 0; c < 3; ++c) e += std::fabs(bilinear(source, us, vs, c) - target.rgb[(size_t(v) * W + u) * 3 + c]);
      err.push_back(e / 3);
    }
  WarpStats s;
  s.used = err.size();
  if (err.empty()) return s;
  for (double e : err) s.mean += e / double(err.size());
  std::nth_element(err.begin(), err.begin() + err.size() / 2, err.end());
  s.median = err[err.size() / 2];
  return s;
}

double rotation_angle_deg(const Rigid& T) {
  double tr = T.R.m[0][0] + T.R.m[1][1] + T.R.m[2][2];
  return std::acos(std::clamp((tr - 1) / 2, -1.0, 1.0)) * 180.0 / 3.141592653589793;
}

bool same(const Rigid& a, const Rigid& b) {
  for (int i = 0; i < 3; ++i) {
    if (a.t[i] != b.t[i]) return false;
    for (int j = 0; j < 3; ++j)
      if (a.R.m[i][j] != b.R.m[i][j]) return false;
  }
  return true;
}

size_t nonzero(const std::vector<float>& v) {
  return size_t(std::count_if(v.begin(), v.end(), [](float z) { return z > 0; }));
}

std::string slurp(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  REQUIRE_MESSAGE(bool(f), "cannot read " << p);
  return std::string(std::istreambuf_iterator<char>(f), {});
}

std::vector<std::string> raw_lines(const fs::path& p) {
  std::istringstream in(slurp(p));
  std::vector<std::string> out;
  for (std::string l; std::getline(in, l) && !l.empty();) out.push_back(l);
  return out;
}
// The entries of a list, resolved as every command resolves them.
std::vector<std::string> lines(const fs::path& p) { return mondi::data::read_path_list(p.string()).paths; }

}  // namespace

TEST_CASE("synth void samples are deterministic per seed, independent of the thread count") {
  SynthOptions o = small_void();
  omp_set_num_threads(1);
  VoidSample a = make_void_sample(o, Split::Train, 5);
  omp_set_num_threads(2);
  VoidSample b = make_void_sample(o, Split::Train, 5);
  for (int f = 0; f < 3; ++f) {
    CHECK(a.frames[f].rgb == b.frames[f].rgb);
    CHECK(a.frames[f].depth == b.frames[f].depth);
  }
  CHECK(a.sparse == b.sparse);
  CHECK(same(a.to_prev, b.to_prev));
  CHECK(same(a.to_next, b.to_next));
  VoidSample c = make_void_sample(small_void(8), Split::Train, 5);
  CHECK(c.frames[1].rgb != a.frames[1].rgb);
  CHECK(c.frames[1].depth != a.frames[1].depth);
  VoidSample d = make_void_sample(o, Split::Test, 5);  // other split, other room
  CHECK(d.frames[1].rgb != a.frames[1].rgb);
  CHECK(d.frames[0].rgb.empty());  // test samples are single frames
}

TEST_CASE("synth void depth, intrinsics and poses are consistent: warping t-1 and t+1 into t reproduces t") {
  SynthOptions o = small_void();
  for (int index : {0, 3, 6, 9}) {  // three different rooms
    CAPTURE(index);
    VoidSample s = make_void_sample(o, Split::Train, index);
    const Frame& t = s.frames[1];
    for (float z : t.depth) {
      REQUIRE(z >= 0.2f);
      REQUIRE(z <= 8.0f);
    }
    // VOID-like motion between t and t±δ: a few cm and a few degrees.
    for (const Rigid* T : {&s.to_prev, &s.to_next}) {
      CHECK(norm(T->t) > 0.003);
      CHECK(norm(T->t) < 0.25);
      CHECK(rotation_angle_deg(*T) > 0.05);
      CHECK(rotation_angle_deg(*T) < 10.0);
    }
    WarpStats prev = warp_error(t, s.frames[0], s.K, s.to_prev), next = warp_error(t, s.frames[2], s.K, s.to_next);
    MESSAGE("sample " << index << ": median/mean |error| (8-bit) prev " << prev.median << "/" << prev.mean << " next "
                      << next.median << "/" << next.mean << " on " << prev.used << "/" << next.used << " px");
    CHECK(prev.used > size_t(0.5 * t.width * t.height));
    CHECK(next.used > size_t(0.5 * t.width * t.height));
    CHECK(prev.median < 3.0);
    CHECK(next.median < 3.0);
    CHECK(prev.mean < 5.0);
    CHECK(next.mean < 5.0);
    // The check has teeth: ignoring the motion gives a clearly larger error.
    WarpStats still = warp_error(t, s.frames[0], s.K, Rigid{});
    CHECK(still.mean > prev.mean + 1.0);
  }
}

TEST_CASE("synth void sparse points: exact counts, nested densities, ground-truth values at corners") {
  SynthOptions o = small_void();
  VoidSample s = make_void_sample(o, Split::Train, 2);
  REQUIRE(s.sparse.size() == 2);
  CHECK(nonzero(s.sparse[0]) == 24);
  CHECK(nonzero(s.sparse[1]) == 60);
  for (size_t i = 0; i < s.sparse[1].size(); ++i) {
    if (s.sparse[0][i] > 0) CHECK(s.sparse[1][i] == s.sparse[0][i]);  // the 24 points are among the 60
    if (s.sparse[1][i] > 0) CHECK(s.sparse[1][i] == s.frames[1].depth[i]);
  }
  SynthOptions d = small_void();
  d.n_points = {};
  d = resolve(d);
  REQUIRE(d.n_points.size() == 1);
  CHECK(d.n_points[0] == 24);  // 0.5 % of 60 x 80
  SynthOptions noisy = small_void();
  noisy.sparse_noise = 0.05;
  VoidSample n = make_void_sample(noisy, Split::Train, 2);
  CHECK(nonzero(n.sparse[0]) == 24);
  CHECK(n.sparse[0] != s.sparse[0]);
}

TEST_CASE("synth kitti: stereo disparity f B / z maps the right image onto the left, LiDAR density near 5 %") {
  SynthOptions o = small_kitti();
  KittiSample s = make_kitti_sample(o, Split::Train, 1);
  const Frame& L = s.left[1];
  const Frame& R = s.right[1];
  size_t with_depth = 0;
  for (float z : L.depth) {
    CHECK(z >= 0.0f);
    CHECK(z <= 80.0f);
    with_depth += z > 0;
  }
  CHECK(with_depth > L.depth.size() / 2);  // sky and beyond-80 m pixels are missing
  // Right camera = left camera translated by +B along x: X_right = X_left - (B, 0, 0).
  Rigid left_to_right{Mat3{}, Vec3{-s.baseline, 0, 0}};
  WarpStats stereo = warp_error(L, R, s.K, left_to_right);
  WarpStats prev = warp_error(L, s.left[0], s.K, s.left_to_prev);
  WarpStats rnext = warp_error(R, s.right[2], s.K, s.right_to_next);
  MESSAGE("kitti median/mean |error|: stereo " << stereo.median << "/" << stereo.mean << " temporal " << prev.median << "/"
                                               << prev.mean << " right temporal " << rnext.median << "/" << rnext.mean);
  CHECK(stereo.used > with_depth * 2 / 5);  // the left border (disparity up to ~30 px) is out of view
  CHECK(stereo.median < 3.0);
  CHECK(stereo.mean < 5.0);
  CHECK(prev.median < 3.0);
  CHECK(rnext.median < 3.0);
  // The same geometry through the disparity: pixel (u, v) of the left image sees the point that the
  // right image shows at (u - f B / z, v), at the same z (rectified pair).
  size_t same_z = 0, checked = 0;
  for (int v = 0; v < L.height; ++v)
    for (int u = 0; u < L.width; ++u) {
      float z = L.depth[size_t(v) * L.width + u];
      if (!(z > 0)) continue;
      long ur = std::lround(u - s.K.fx * s.baseline / z);
      if (ur < 0) continue;
      ++checked;
      same_z += std::fabs(R.depth[size_t(v) * R.width + ur] - z) < 0.03 * z;
    }
  CHECK(checked > 0);
  CHECK(same_z > 0.85 * checked);
  double density = double(nonzero(s.sparse_left)) / double(L.depth.size());
  double density_r = double(nonzero(s.sparse_right)) / double(L.depth.size());
  MESSAGE("lidar density left " << density << " right " << density_r);
  CHECK(density > 0.03);
  CHECK(density < 0.07);
  CHECK(density_r > 0.02);
  // LiDAR points agree with the ground truth except where the LiDAR (behind and above the camera)
  // sees past an occluder.
  size_t agree = 0, total = 0;
  for (size_t i = 0; i < s.sparse_left.size(); ++i) {
    if (!(s.sparse_left[i] > 0)) continue;
    ++total;
    agree += std::fabs(s.sparse_left[i] - L.depth[i]) < 0.03 * L.depth[i];
  }
  CHECK(agree > 0.85 * total);
  KittiSample again = make_kitti_sample(o, Split::Train, 1);
  CHECK(again.right[0].rgb == s.right[0].rgb);
  CHECK(again.sparse_right == s.sparse_right);
}

TEST_CASE("synth writes the VOID layout: lists, triplets, 16-bit depth, validity, K, poses; same seed same bytes") {
  fs::path root = fs::temp_directory_path() / ("mondi_test_synth_" + std::to_string(::getpid()));
  fs::remove_all(root);
  SynthOptions o;
  o.output_path = (root / "a").string();
  o.seed = 3;
  o.height = 30;
  o.width = 40;
  o.n_train = 3;
  o.n_val = 1;
  o.n_test = 2;
  o.n_points = {6, 12};
  o.samples_per_sequence = 2;
  o.progress = false;
  o.preview = 1;
  write_synth_dataset(o);
  fs::path a = root / "a";
  Image8 preview = read_png8((a / "preview/train_0000.png").string());
  CHECK(preview.W == 120);
  CHECK(preview.H == 30);
  for (const char* d : {"6", "12"}) {
    for (const char* what : {"image", "sparse_depth", "validity_map", "ground_truth", "intrinsics", "pose"})
      CHECK(lines(a / "training/void" / (std::string("void_train_") + what + "_" + d + ".txt")).size() == 3);
    for (const char* what : {"image", "sparse_depth", "validity_map", "ground_truth", "intrinsics"}) {
      CHECK(lines(a / "validation/void" / (std::string("void_val_") + what + "_" + d + ".txt")).size() == 1);
      CHECK(lines(a / "testing/void" / (std::string("void_test_") + what + "_" + d + ".txt")).size() == 2);
    }
  }
  SynthOptions r = resolve(o);
  VoidSample s = make_void_sample(r, Split::Train, 2);
  auto image = lines(a / "training/void/void_train_image_12.txt");
  // Entries are relative to the dataset root (the folder two levels above training/void/).
  CHECK(raw_lines(a / "training/void/void_train_image_12.txt")[2].rfind("data/void_synth/data/", 0) == 0);
  CHECK(fs::path(image[2]) == fs::absolute(a).lexically_normal() / raw_lines(a / "training/void/void_train_image_12.txt")[2]);
  Image8 trip = read_png8(image[2]);
  CHECK(trip.W == 120);
  CHECK(trip.H == 30);
  for (int y = 0; y < 30; ++y)
    for (int x = 0; x < 40; ++x)
      for (int c = 0; c < 3; ++c) {
        REQUIRE(trip.px[(size_t(y) * 120 + x) * 3 + c] == s.frames[0].rgb[(size_t(y) * 40 + x) * 3 + c]);
        REQUIRE(trip.px[(size_t(y) * 120 + 80 + x) * 3 + c] == s.frames[2].rgb[(size_t(y) * 40 + x) * 3 + c]);
      }
  Image16 gt = read_png16(lines(a / "training/void/void_train_ground_truth_12.txt")[2]);
  Image16 sp = read_png16(lines(a / "training/void/void_train_sparse_depth_12.txt")[2]);
  Image16 vm = read_png16(lines(a / "training/void/void_train_validity_map_12.txt")[2]);
  size_t points = 0;
  for (size_t i = 0; i < gt.px.size(); ++i) {
    REQUIRE(gt.px[i] == uint16_t(std::floor(s.frames[1].depth[i] * 256.0)));
    REQUIRE(sp.px[i] == uint16_t(std::floor(s.sparse[1][i] * 256.0)));
    REQUIRE((vm.px[i] == 0 || vm.px[i] == 256));
    REQUIRE((vm.px[i] == 256) == (sp.px[i] > 0));
    points += vm.px[i] == 256;
  }
  CHECK(points == 12);
  Tensor K = load_npy(lines(a / "training/void/void_train_intrinsics_12.txt")[2], DType::F64);
  CHECK(K.at({0, 0}) == doctest::Approx(32.0));
  CHECK(K.at({1, 2}) == doctest::Approx(15.0));
  CHECK(K.at({2, 2}) == 1.0);
  std::istringstream pose(slurp(lines(a / "training/void/void_train_pose_12.txt")[2]));
  double m[2][16];
  for (auto& mat : m)
    for (double& x : mat) REQUIRE(bool(pose >> x));
  for (int i = 0; i < 3; ++i) {
    CHECK(m[0][4 * i + 3] == doctest::Approx(s.to_prev.t[i]).epsilon(1e-8));
    CHECK(m[1][4 * i + 3] == doctest::Approx(s.to_next.t[i]).epsilon(1e-8));
    for (int j = 0; j < 3; ++j) CHECK(m[0][4 * i + j] == doctest::Approx(s.to_prev.R.m[i][j]).epsilon(1e-8));
  }
  CHECK(m[0][15] == 1.0);
  CHECK(read_png8(lines(a / "testing/void/void_test_image_6.txt")[1]).W == 40);  // single frames

  o.output_path = (root / "b").string();
  write_synth_dataset(o);
  for (const char* list : {"training/void/void_train_image_6.txt", "training/void/void_train_sparse_depth_6.txt",
                           "testing/void/void_test_ground_truth_12.txt", "training/void/void_train_pose_12.txt"}) {
    auto la = lines(a / list), lb = lines(root / "b" / list);
    REQUIRE(la.size() == lb.size());
    for (size_t i = 0; i < la.size(); ++i) CHECK(slurp(la[i]) == slurp(lb[i]));
  }
  fs::remove_all(root);
}

TEST_CASE("synth writes the KITTI layout with left/right lists and [f, B]") {
  fs::path root = fs::temp_directory_path() / ("mondi_test_synth_kitti_" + std::to_string(::getpid()));
  fs::remove_all(root);
  SynthOptions o;
  o.output_path = root.string();
  o.mode = SynthMode::Kitti;
  o.height = 32;
  o.width = 104;
  o.n_train = 2;
  o.n_val = 1;
  o.n_test = 1;
  o.progress = false;
  write_synth_dataset(o);
  for (const char* prefix : {"kitti_train_", "kitti_train_nonstatic_"})
    for (const char* what : {"images", "sparse_depth", "ground_truth", "focal_length_baseline", "intrinsics", "pose"})
      for (const char* side : {"left", "right"})
        CHECK(lines(root / "training/kitti" / (std::string(prefix) + what + "_" + side + ".txt")).size() == 2);
  for (const char* what : {"image", "sparse_depth", "ground_truth", "intrinsics"}) {
    CHECK(lines(root / "validation/kitti" / (std::string("kitti_val_") + what + ".txt")).size() == 1);
    CHECK(lines(root / "testing/kitti" / (std::string("kitti_test_") + what + ".txt")).size() == 1);
  }
  Tensor fb = load_npy(lines(root / "training/kitti/kitti_train_focal_length_baseline_right.txt")[0], DType::F64);
  CHECK(fb.numel() == 2);
  CHECK(fb.to_vector()[1] == doctest::Approx(0.54));
  CHECK(fb.to_vector()[0] == doctest::Approx(721.5377 / 1242.0 * 104));
  CHECK(read_png8(lines(root / "training/kitti/kitti_train_images_right.txt")[1]).W == 3 * 104);
  CHECK(png_is_16bit(lines(root / "training/kitti/kitti_train_sparse_depth_left.txt")[1]));
  fs::remove_all(root);
}

TEST_CASE("synth options: bad values are errors naming the flag") {
  SynthOptions o;
  o.n_train = -1;
  CHECK_THROWS_WITH_AS(resolve(o), doctest::Contains("--n_train"), std::invalid_argument);
  o = SynthOptions{};
  o.n_points = {0};
  CHECK_THROWS_WITH_AS(resolve(o), doctest::Contains("--n_points"), std::invalid_argument);
  o = SynthOptions{};
  o.height = 3;
  CHECK_THROWS_WITH_AS(resolve(o), doctest::Contains("--height"), std::invalid_argument);
  o = SynthOptions{};
  CHECK_THROWS_WITH_AS(write_synth_dataset(o), doctest::Contains("--output_path"), std::invalid_argument);
}
