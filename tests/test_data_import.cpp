#include <doctest/doctest.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "data_fixture.h"
#include "engine/png.h"
#include "train/data/corner_points.h"
#include "train/data/dataset.h"
#include "train/data/import_rgbd.h"
#include "train/data/path_list.h"

using namespace mondi;
using namespace mondi::data;
using namespace mondi::data::testing;
namespace fs = std::filesystem;

namespace {

const std::string kShared = MONDI_RGBD_SAMPLES_DIR;

bool have(const std::string& sub) {
  if (!kShared.empty() && fs::exists(kShared + "/" + sub)) return true;
  MESSAGE("skipping: shared RGB-D sample " << kShared << "/" << sub << " is absent");
  return false;
}

int64_t count_files(const fs::path& dir) {
  int64_t n = 0;
  for (const auto& e : fs::directory_iterator(dir)) n += e.is_regular_file();
  return n;
}

int64_t nonzeros(const Tensor& t) {
  int64_t n = 0;
  for (double v : t.to_vector()) n += v > 0;
  return n;
}

Mat4 read_c2w(const std::string& path) {
  std::ifstream f(path);
  Mat4 T{};
  for (auto& x : T) f >> x;
  return T;
}

// Mean |I_src(π(K T K⁻¹ d x)) − I_t(x)| (grey, nearest neighbour) over pixels with depth that land inside.
double warp_error(const Tensor& img_t, const Tensor& img_src, const Tensor& depth_t, const Mat3& K, const Mat4& T) {
  const int64_t H = img_t.dim(0), W = img_t.dim(1);
  double sum = 0;
  int64_t n = 0;
  auto grey = [](const Tensor& im, int64_t y, int64_t x) {
    const float* p = im.data<float>() + (y * im.dim(1) + x) * 3;
    return 0.299 * p[0] + 0.587 * p[1] + 0.114 * p[2];
  };
  for (int64_t y = 0; y < H; y += 2)
    for (int64_t x = 0; x < W; x += 2) {
      const double d = depth_t.data<float>()[y * W + x];
      if (!(d > 0)) continue;
      const double X = (double(x) - K[2]) / K[0] * d, Y = (double(y) - K[5]) / K[4] * d, Z = d;
      const double Xs = T[0] * X + T[1] * Y + T[2] * Z + T[3], Ys = T[4] * X + T[5] * Y + T[6] * Z + T[7],
                   Zs = T[8] * X + T[9] * Y + T[10] * Z + T[11];
      if (Zs <= 0) continue;
      const int64_t u = std::lround(K[0] * Xs / Zs + K[2]), v = std::lround(K[4] * Ys / Zs + K[5]);
      if (u < 0 || v < 0 || u >= W || v >= H) continue;
      sum += std::abs(grey(img_src, v, u) - grey(img_t, y, x));
      ++n;
    }
  return sum / double(n);
}

}  // namespace

TEST_CASE("corner sparse depth: exact count, only valid pixels, corners of a checkerboard first") {
  const int64_t H = 40, W = 48;
  Tensor img = Tensor::empty({H, W, 3});
  for (int64_t y = 0; y < H; ++y)
    for (int64_t x = 0; x < W; ++x)
      for (int c = 0; c < 3; ++c) img.data<float>()[(y * W + x) * 3 + c] = ((y / 8 + x / 8) % 2) ? 200.0f : 30.0f;
  Tensor depth = Tensor::full({H, W}, 2.0);
  for (int64_t x = 0; x < W; ++x) depth.data<float>()[x] = 0;  // first row invalid
  Tensor sp = corner_sparse_depth(img, depth, {.n_points = 20, .min_distance = 4});
  CHECK(nonzeros(sp) == 20);
  int near_corner = 0;
  for (int64_t y = 0; y < H; ++y)
    for (int64_t x = 0; x < W; ++x)
      if (sp.at({y, x}) > 0) {
        CHECK(sp.at({y, x}) == 2.0);
        CHECK(y > 0);
        const int64_t dy = std::min(y % 8, 8 - y % 8), dx = std::min(x % 8, 8 - x % 8);
        near_corner += dy <= 1 && dx <= 1;
      }
  CHECK(near_corner == 20);  // 4x5 interior checker corners ≥ 4 px apart fill the 20 points
  CHECK(nonzeros(corner_sparse_depth(img, depth, {.n_points = 5000, .min_distance = 4})) == H * W - W);  // capped at the valid pixels
  CHECK(corner_sparse_depth(img, depth, {.n_points = 20, .min_distance = 4}).to_vector() == sp.to_vector());  // deterministic
}

TEST_CASE("corner sampler: nested selections, the depth cap and the box / no-top-up variant") {
  const int64_t H = 48, W = 64;
  Tensor img = Tensor::empty({H, W, 3});
  for (int64_t y = 0; y < H; ++y)
    for (int64_t x = 0; x < W; ++x)
      for (int c = 0; c < 3; ++c) img.data<float>()[(y * W + x) * 3 + c] = ((y / 6 + x / 6) % 2) ? 210.0f : 20.0f;
  Tensor depth = Tensor::empty({H, W});
  for (int64_t i = 0; i < H * W; ++i) depth.data<float>()[i] = i % W < W / 2 ? 2.0f : 12.0f;  // right half beyond 8 m
  CornerOptions o{.n_points = 300, .min_distance = 4};
  const std::vector<int64_t> order = corner_point_order(img, depth, o, o.n_points);
  CHECK(order.size() == 300);
  for (int64_t i : order) CHECK(depth.data<float>()[i] == 2.0f);  // the default cap of 8 m
  for (int k : {1, 17, 60, 299}) {
    CAPTURE(k);
    const std::vector<int64_t> fewer = corner_point_order(img, depth, o, k);
    CHECK(fewer == std::vector<int64_t>(order.begin(), order.begin() + k));  // a prefix: nested subsets
    CornerOptions ok = o;
    ok.n_points = k;
    const Tensor sk = corner_sparse_depth(img, depth, ok);
    CHECK(nonzeros(sk) == k);
    for (int64_t i : fewer) CHECK(sk.data<float>()[i] == 2.0f);
  }
  o.max_depth = 0;  // no cap: the far half is sampled too
  int far = 0;
  for (int64_t i : corner_point_order(img, depth, o, o.n_points)) far += depth.data<float>()[i] > 8;
  CHECK(far > 0);
  // The variant: unweighted window, corners only; spaced, never within 2 px of the border, fewer than asked.
  o = CornerOptions{.n_points = 1000, .min_distance = 5, .window = CornerWindow::Box5, .top_up = false};
  const std::vector<int64_t> box = corner_point_order(img, depth, o, o.n_points);
  CHECK(box.size() > 10);
  CHECK(box.size() < 1000);
  for (std::size_t a = 0; a < box.size(); ++a) {
    const int64_t y = box[a] / W, x = box[a] % W;
    CHECK(y >= 2);
    CHECK(x >= 2);
    CHECK(y < H - 2);
    CHECK(x < W - 2);
    for (std::size_t b = a + 1; b < box.size(); ++b) {
      const int64_t dy = box[b] / W - y, dx = box[b] % W - x;
      CHECK(dy * dy + dx * dx >= 25);
    }
  }
  CHECK_THROWS_AS(corner_point_order(img, Tensor::zeros({H, W + 1}), o, 5), std::invalid_argument);
}

TEST_CASE("import-rgbd on the SUN3D sample: files, K, poses, loadable as a dataset") {
  if (!have("sun3d-studyroom")) return;
  auto out = temp_folder("import_sun3d");
  ImportOptions o;
  o.input = kShared + "/sun3d-studyroom";
  o.output = out.string();
  ImportResult r = import_rgbd(o);
  CHECK(r.sequence.format == "sun3d");
  CHECK(r.sequence.frames.size() == 5);
  CHECK(r.n_triplets == 1);  // only 000001 has both neighbours (000000, 000002)
  CHECK(r.n_singles == 5);   // --singles all (the default): every frame is also a test sample
  CHECK(r.wrote_poses);
  const fs::path base = out / "data" / "sun3d-studyroom";
  CHECK(count_files(base / "image") == 1);
  CHECK(count_files(base / "image_single") == 4);
  CHECK(count_files(base / "ground_truth") == 5);
  CHECK(count_files(base / "sparse_depth") == 5);
  CHECK(count_files(base / "validity_map") == 5);
  CHECK(count_files(base / "pose") == 1);
  CHECK(r.lists.size() == 11);
  Mat3 K = read_intrinsics((base / "K.npy").string());
  CHECK(K[0] == doctest::Approx(570.342205));
  CHECK(K[2] == 320.0);
  CHECK(K[5] == 240.0);
  CHECK(read_intrinsics((base / "K.txt").string())[4] == doctest::Approx(570.342205).epsilon(1e-12));

  // Ground truth = raw mm / 1000 on the 1/256 m grid; sparse points = ground truth at ~0.5% of pixels.
  Image16 raw = read_png16(kShared + "/sun3d-studyroom/frame-000001.depth.png");
  Tensor gt = read_depth((base / "ground_truth/frame-000001.png").string());
  for (std::size_t i = 0; i < raw.px.size(); i += 97)
    CHECK(double(gt.data<float>()[i]) == std::floor(raw.px[i] / 1000.0 * 256.0) / 256.0);

  DatasetConfig dc;
  dc.root = out.string();
  dc.stream0.image = (out / "train_image.txt").string();
  dc.stream0.sparse_depth = (out / "train_sparse_depth.txt").string();
  dc.stream0.ground_truth = (out / "train_ground_truth.txt").string();
  dc.stream0.intrinsics = (out / "train_intrinsics.txt").string();
  dc.stream0.validity_map = (out / "train_validity_map.txt").string();
  dc.stream0.pose = (out / "train_pose.txt").string();
  dc.load_validity_maps = true;
  Dataset ds(dc);
  REQUIRE(ds.size() == 1);
  Sample s = ds.load(0);
  CHECK(s.height() == 480);
  CHECK(s.width() == 640);
  CHECK(nonzeros(s.sparse_depth) == 1536);  // round(0.005 · 640 · 480)
  CHECK(s.validity.to_vector() == validity_from_depth(s.sparse_depth).to_vector());
  for (int64_t i = 0; i < s.sparse_depth.numel(); ++i)
    if (s.sparse_depth.data<float>()[i] > 0) CHECK(s.sparse_depth.data<float>()[i] == s.ground_truth.data<float>()[i]);
  CHECK(s.image.to_vector() == read_image(kShared + "/sun3d-studyroom/frame-000001.color.png").to_vector());
  CHECK(s.image_prev.to_vector() == read_image(kShared + "/sun3d-studyroom/frame-000000.color.png").to_vector());
  CHECK(s.image_next.to_vector() == read_image(kShared + "/sun3d-studyroom/frame-000002.color.png").to_vector());

  // Pose round trip: T_{1->0} = inv(T_0) T_1 from the camera-to-world files, and T_{1->0} inv(T_{1->2}) = T_{2->0}.
  REQUIRE(s.has_pose);
  Mat4 c0 = read_c2w(kShared + "/sun3d-studyroom/frame-000000.pose.txt");
  Mat4 c1 = read_c2w(kShared + "/sun3d-studyroom/frame-000001.pose.txt");
  Mat4 c2 = read_c2w(kShared + "/sun3d-studyroom/frame-000002.pose.txt");
  Mat4 want_prev = mat4_mul(mat4_rigid_inverse(c0), c1), want_next = mat4_mul(mat4_rigid_inverse(c2), c1);
  for (int i = 0; i < 16; ++i) {
    CHECK(s.T_to_prev[std::size_t(i)] == doctest::Approx(want_prev[std::size_t(i)]).epsilon(1e-12));
    CHECK(s.T_to_next[std::size_t(i)] == doctest::Approx(want_next[std::size_t(i)]).epsilon(1e-12));
  }
  Mat4 t20 = mat4_mul(s.T_to_prev, mat4_rigid_inverse(s.T_to_next)), want20 = mat4_mul(mat4_rigid_inverse(c0), c2);
  for (int i = 0; i < 16; ++i) CHECK(t20[std::size_t(i)] == doctest::Approx(want20[std::size_t(i)]).epsilon(1e-5));
  const double baseline = std::hypot(s.T_to_prev[3], s.T_to_prev[7], s.T_to_prev[11]);
  CHECK(baseline > 0.005);  // README: about 1.5 cm per frame
  CHECK(baseline < 0.05);
  // The convention (points of camera t into camera t-1) makes the warp photometrically consistent:
  // the true pose beats both the identity and the inverted pose.
  const double e_true = warp_error(s.image, s.image_prev, s.ground_truth, s.K, s.T_to_prev);
  const double e_id = warp_error(s.image, s.image_prev, s.ground_truth, s.K, mat4_identity());
  const double e_inv = warp_error(s.image, s.image_prev, s.ground_truth, s.K, mat4_rigid_inverse(s.T_to_prev));
  MESSAGE("warp error t-1 -> t (grey levels): true pose " << e_true << ", identity " << e_id << ", inverted " << e_inv);
  CHECK(e_true < e_id);
  CHECK(e_true < e_inv);

  DatasetConfig tc;
  tc.root = out.string();
  tc.triplets = false;
  tc.stream0.image = (out / "test_image.txt").string();
  tc.stream0.sparse_depth = (out / "test_sparse_depth.txt").string();
  tc.stream0.ground_truth = (out / "test_ground_truth.txt").string();
  tc.stream0.intrinsics = (out / "test_intrinsics.txt").string();
  Dataset test(tc);
  CHECK(test.size() == 5);
  CHECK_FALSE(test.load(3).has_triplet());
  fs::remove_all(out);
}

TEST_CASE("import-rgbd on the TUM sample (plain N.png / N_depth.png, intrinsics from flags)") {
  if (!have("tum-fr2-desk")) return;
  auto out = temp_folder("import_tum");
  ImportOptions o;
  o.input = kShared + "/tum-fr2-desk";
  o.output = out.string();
  std::string e = error_of([&] { import_rgbd(o); });
  CHECK(e.find("no camera-intrinsics.txt") != std::string::npos);
  CHECK(e.find("tum-fr2-desk") != std::string::npos);
  o.K = Mat3{520.9, 0, 325.1, 0, 521.0, 249.7, 0, 0, 1};
  o.n_points = 500;
  e = error_of([&] { import_rgbd(o); });  // the plain layout does not say its unit
  CHECK(e.find("--depth_scale") != std::string::npos);
  o.depth_scale = 5000;
  ImportResult r = import_rgbd(o);
  CHECK(r.sequence.format == "plain");
  CHECK(r.sequence.depth_scale == 5000);
  CHECK(r.n_triplets == 0);  // frames 1 and 2 only: no frame has both neighbours
  CHECK(r.n_singles == 2);
  CHECK_FALSE(r.wrote_poses);
  CHECK(r.lists.size() == 5);
  CHECK_FALSE(fs::exists(out / "train_image.txt"));
  const fs::path base = out / "data" / "tum-fr2-desk";
  CHECK(count_files(base / "image_single") == 2);
  CHECK(read_intrinsics((base / "K.txt").string()) == *o.K);
  Image16 raw = read_png16(kShared + "/tum-fr2-desk/2_depth.png");
  Tensor gt = read_depth((base / "ground_truth/2.png").string());
  for (std::size_t i = 0; i < raw.px.size(); i += 89)
    CHECK(double(gt.data<float>()[i]) == std::floor(raw.px[i] / 5000.0 * 256.0) / 256.0);
  CHECK(nonzeros(read_depth((base / "sparse_depth/2.png").string())) == 500);
  fs::remove_all(out);
}

TEST_CASE("import-rgbd: a TUM folder with rgb.txt, depth.txt and groundtruth.txt") {
  const double kYaw = 10.0 * 3.14159265358979323846 / 180.0;
  auto in = temp_folder("import_tum_txt_in"), out = temp_folder("import_tum_txt_out");
  fs::create_directories(in / "rgb");
  fs::create_directories(in / "depth");
  std::ofstream rgb(in / "rgb.txt"), dep(in / "depth.txt"), gt(in / "groundtruth.txt");
  rgb << "# timestamp filename\n";
  dep << "# timestamp filename\n";
  gt << "# timestamp tx ty tz qx qy qz qw\n";
  for (int k = 0; k < 4; ++k) {
    const double t = 100.0 + 0.033 * k;
    write_image((in / ("rgb/" + std::to_string(k) + ".png")).string(), test_image(12, 16, uint64_t(k)));
    Tensor d = Tensor::full({12, 16}, 1.0 + 0.1 * k);
    write_depth_png((in / ("depth/" + std::to_string(k) + ".png")).string(), d, 5000.0);
    char line[128];
    std::snprintf(line, sizeof line, "%.6f rgb/%d.png\n", t, k);
    rgb << line;
    std::snprintf(line, sizeof line, "%.6f depth/%d.png\n", t + 0.004, k);
    dep << line;
    // yaw of 10° more per frame about z, as an unnormalised quaternion (norm 2)
    const double half = 0.5 * kYaw * k;
    std::snprintf(line, sizeof line, "%.6f %.3f 0 0 0 0 %.17g %.17g\n", t - 0.002, 0.1 * k, 2 * std::sin(half),
                  2 * std::cos(half));
    gt << line;
  }
  rgb.close(), dep.close(), gt.close();
  ImportOptions o;
  o.input = in.string();
  o.output = out.string();
  o.K = Mat3{20, 0, 8, 0, 20, 6, 0, 0, 1};
  o.n_points = 10;
  o.nested_points = {4, 7};
  ImportResult r = import_rgbd(o);
  CHECK(r.sequence.format == "tum");
  CHECK(r.sequence.frames.size() == 4);
  CHECK(r.n_triplets == 2);
  CHECK(r.n_singles == 4);  // --singles all
  // Nested subsets: the k-point maps hold exactly k of the main map's points, with the same depth, and
  // the 4-point set lies inside the 7-point set; their lists are aligned with the main lists.
  const fs::path seq = out / "data" / in.filename();
  for (const char* name : {"100.000000", "100.033000", "100.066000", "100.099000"}) {
    CAPTURE(name);
    const Tensor all = read_depth((seq / "sparse_depth" / (std::string(name) + ".png")).string());
    const Tensor s4 = read_depth((seq / "sparse_depth_4" / (std::string(name) + ".png")).string());
    const Tensor s7 = read_depth((seq / "sparse_depth_7" / (std::string(name) + ".png")).string());
    CHECK(nonzeros(all) == 10);
    CHECK(nonzeros(s4) == 4);
    CHECK(nonzeros(s7) == 7);
    for (int64_t i = 0; i < all.numel(); ++i) {
      if (s4.data<float>()[i] > 0) CHECK(s7.data<float>()[i] == s4.data<float>()[i]);
      if (s7.data<float>()[i] > 0) CHECK(all.data<float>()[i] == s7.data<float>()[i]);
    }
    CHECK(read_validity((seq / "validity_map_4" / (std::string(name) + ".png")).string()).to_vector() ==
          validity_from_depth(s4).to_vector());
  }
  for (const char* split : {"train", "test"}) {
    const PathList full = read_path_list((out / (std::string(split) + "_sparse_depth.txt")).string(), out.string());
    const PathList nested = read_path_list((out / (std::string(split) + "_sparse_depth_4.txt")).string(), out.string());
    REQUIRE(full.size() == nested.size());
    for (std::size_t i = 0; i < full.size(); ++i)
      CHECK(fs::path(full.paths[i]).filename() == fs::path(nested.paths[i]).filename());
    CHECK(fs::exists(out / (std::string(split) + "_validity_map_7.txt")));
  }
  o.nested_points = {10};
  CHECK(error_of([&] { import_rgbd(o); }).find("--nested_points: 10 must be at least 1 and below --n_points (10)") !=
        std::string::npos);
  o.nested_points = {4, 4};
  CHECK(error_of([&] { import_rgbd(o); }).find("given twice") != std::string::npos);
  o.nested_points = {};
  REQUIRE(r.wrote_poses);
  RelativePoses p = read_pose_file((out / "data" / in.filename() / "pose" / "100.033000.txt").string());
  // Frame 1: T_{t→t−1} = T_0⁻¹ T_1 = [R(θ), (0.1, 0, 0)]; T_{t→t+1} = T_2⁻¹ T_1 = [R(−θ), R(−2θ)(−0.1, 0, 0)].
  CHECK(p.to_prev[0] == doctest::Approx(std::cos(kYaw)));
  CHECK(p.to_prev[1] == doctest::Approx(-std::sin(kYaw)));
  CHECK(p.to_prev[4] == doctest::Approx(std::sin(kYaw)));
  CHECK(p.to_prev[3] == doctest::Approx(0.1));
  CHECK(p.to_prev[7] == doctest::Approx(0.0));
  CHECK(p.to_next[1] == doctest::Approx(std::sin(kYaw)));
  CHECK(p.to_next[3] == doctest::Approx(-0.1 * std::cos(2 * kYaw)));
  CHECK(p.to_next[7] == doctest::Approx(0.1 * std::sin(2 * kYaw)));
  CHECK(p.to_next[15] == 1.0);
  Tensor g = read_depth((out / "data" / in.filename() / "ground_truth" / "100.033000.png").string());
  CHECK(g.at({3, 4}) == std::floor(1.1 * 256) / 256);
  CHECK(r.n_triplets_posed == 2);
  // The motion capture lost the last frame: the second triplet (frames 1, 2, 3) has no pose, so no pose
  // list is written, and the result says how many triplets lack one.
  {
    std::ifstream all(in / "groundtruth.txt");
    std::string text, line;
    for (int i = 0; i < 4 && std::getline(all, line); ++i) text += line + "\n";  // header + frames 0..2
    all.close();
    std::ofstream(in / "groundtruth.txt") << text;
  }
  auto out2 = temp_folder("import_tum_txt_gap_out");
  o.output = out2.string();
  r = import_rgbd(o);
  CHECK(r.n_triplets == 2);
  CHECK(r.n_triplets_posed == 1);
  CHECK_FALSE(r.wrote_poses);
  CHECK_FALSE(fs::exists(out2 / "train_pose.txt"));
  fs::remove_all(in);
  fs::remove_all(out);
  fs::remove_all(out2);
}

TEST_CASE("import-rgbd errors name the folder") {
  ImportOptions o;
  o.input = "/nonexistent/folder";
  o.output = "/tmp/x";
  CHECK(error_of([&] { import_rgbd(o); }) == "import-rgbd: /nonexistent/folder: not a folder");
  auto empty = temp_folder("import_empty");
  o.input = empty.string();
  CHECK(error_of([&] { import_rgbd(o); }).find("no known layout") != std::string::npos);
  o.format = "nope";
  CHECK(error_of([&] { import_rgbd(o); }).find("--format must be") != std::string::npos);
  fs::remove_all(empty);
}
