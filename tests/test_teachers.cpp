#include <doctest/doctest.h>
#include <omp.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <limits>
#include <vector>

#include "engine/image_file.h"
#include "engine/png.h"
#include "engine/rng.h"
#include "model/teachers/geodesic_fill.h"
#include "model/teachers/harmonic_fill.h"
#include "model/teachers/image_filters.h"
#include "model/teachers/ip_basic.h"
#include "model/teachers/nearest_fill.h"
#include "model/teachers/teacher.h"
#include "model/teachers/teacher_output.h"
#include "train/data/corner_points.h"
#include "train/eval/metrics.h"
#include "train/eval/simulate_sparse.h"

using namespace mondi;
using namespace mondi::teachers;

namespace {

// A piecewise-planar scene: a tilted background plane, a fronto-parallel box in front of it and a
// slanted floor strip, each region with its own colour and a mild texture.
struct Scene {
  Tensor depth, image;
};
Scene make_scene(int H, int W) {
  Scene s{Tensor::zeros({H, W}), Tensor::zeros({H, W, 3})};
  float* d = s.depth.data<float>();
  float* im = s.image.data<float>();
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      std::size_t i = std::size_t(y) * W + x;
      double z = 3.0 + 0.01 * x + 0.004 * y;
      double r = 60, g = 120, b = 200;
      if (y > 3 * H / 4) {
        z = 1.5 + 0.02 * (H - y);
        r = 140, g = 110, b = 60;
      }
      if (y >= H / 4 && y < H / 2 + 5 && x >= W / 3 && x < W / 3 + W / 4) {
        z = 1.2;
        r = 220, g = 40, b = 40;
      }
      double t = 15.0 * (((x / 4) + (y / 4)) % 2);
      d[i] = float(z);
      im[3 * i] = float(r + t);
      im[3 * i + 1] = float(g + t);
      im[3 * i + 2] = float(std::min(255.0, b + t));
    }
  return s;
}

double mae_m(const Tensor& a, const Tensor& b) {
  auto x = a.to_vector(), y = b.to_vector();
  double s = 0;
  for (std::size_t i = 0; i < x.size(); ++i) s += std::fabs(x[i] - y[i]);
  return s / double(x.size());
}

bool bitwise_equal(const Tensor& a, const Tensor& b) {
  return a.shape() == b.shape() && std::memcmp(a.raw(), b.raw(), a.bytes()) == 0;
}

Tensor grid_sparse(const Tensor& depth, int step) {
  const int H = int(depth.dim(0)), W = int(depth.dim(1));
  Tensor s = Tensor::zeros({H, W});
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x)
      if ((y % step == 0 || y == H - 1) && (x % step == 0 || x == W - 1))
        s.data<float>()[std::size_t(y) * W + x] = depth.data<float>()[std::size_t(y) * W + x];
  return s;
}

}  // namespace

TEST_CASE("nearest_labels is the exact Euclidean nearest point (brute force), odd sizes and ties") {
  for (auto [H, W, density, seed] : std::vector<std::tuple<int, int, double, int>>{
           {7, 9, 0.1, 1}, {1, 13, 0.2, 2}, {11, 1, 0.3, 3}, {23, 31, 0.02, 4}, {17, 40, 0.005, 5}, {5, 5, 1.0, 6}}) {
    Rng rng(seed, stream_id("nn_test"));
    std::vector<uint8_t> valid(std::size_t(H) * W, 0);
    for (std::size_t i = 0; i < valid.size(); ++i) valid[i] = rng.uniform(i) < density;
    valid[rng.below(999, valid.size())] = 1;
    NearestLabels nl = nearest_labels(valid, H, W);
    for (int y = 0; y < H; ++y)
      for (int x = 0; x < W; ++x) {
        int64_t best = std::numeric_limits<int64_t>::max();
        for (int yy = 0; yy < H; ++yy)
          for (int xx = 0; xx < W; ++xx)
            if (valid[std::size_t(yy) * W + xx])
              best = std::min<int64_t>(best, int64_t(yy - y) * (yy - y) + int64_t(xx - x) * (xx - x));
        std::size_t i = std::size_t(y) * W + x;
        REQUIRE(nl.dist2[i] == best);
        int l = nl.label[i];
        REQUIRE(l >= 0);
        CHECK(valid[l]);
        int ly = l / W, lx = l % W;
        CHECK(int64_t(ly - y) * (ly - y) + int64_t(lx - x) * (lx - x) == best);
      }
  }
  // Symmetric tie: two points at equal distance from the middle column; the rule is fixed.
  std::vector<uint8_t> v(1 * 5, 0);
  v[0] = v[4] = 1;
  NearestLabels a = nearest_labels(v, 1, 5), b = nearest_labels(v, 1, 5);
  CHECK(a.label[2] == b.label[2]);
  CHECK(a.label[2] == 4);  // the row pass keeps the parabola of the larger column at an exact tie
  CHECK_THROWS_AS(nearest_labels(std::vector<uint8_t>(6, 0), 2, 3), std::invalid_argument);
}

TEST_CASE("nearest fill is exact at the points and on piecewise-constant regions") {
  const int H = 40, W = 60;
  Tensor gt = Tensor::zeros({H, W}), sparse = Tensor::zeros({H, W});
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) gt.data<float>()[y * W + x] = x < 30 ? 1.0f : 2.5f;
  // Points on a 5-pixel lattice at x, y ≡ 2 (mod 5); the region boundary x = 30 lies between lattice columns
  // 27 and 32 (x = 29 is nearer 27, x = 30 nearer 32), so the Voronoi fill reproduces both regions exactly.
  for (int y = 2; y < H; y += 5)
    for (int x = 2; x < W; x += 5) sparse.data<float>()[y * W + x] = gt.data<float>()[y * W + x];
  Tensor out = nearest_fill(sparse, Tensor(), Tensor());
  for (int i = 0; i < H * W; ++i)
    if (sparse.data<float>()[i] > 0) REQUIRE(out.data<float>()[i] == sparse.data<float>()[i]);
  int wrong = 0;
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) wrong += out.data<float>()[y * W + x] != gt.data<float>()[y * W + x];
  CHECK(wrong == 0);
}

TEST_CASE("harmonic fill: exact on a plane constrained on two full columns, near-exact on a sampled plane") {
  const int H = 33, W = 47;
  Tensor sparse = Tensor::zeros({H, W});
  for (int y = 0; y < H; ++y) {
    sparse.data<float>()[y * W + 0] = 2.0f;
    sparse.data<float>()[y * W + W - 1] = 2.0f + 0.05f * (W - 1);
  }
  HarmonicStats st;
  Tensor u = harmonic_fill(sparse, HarmonicOptions{1e-10, 20000}, &st);
  CHECK(st.converged);
  double maxerr = 0;
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) maxerr = std::max(maxerr, std::fabs(u.data<float>()[y * W + x] - (2.0 + 0.05 * x)));
  CHECK(maxerr < 1e-5);

  Scene sc = make_scene(96, 128);
  Tensor plane = Tensor::zeros({96, 128});
  for (int y = 0; y < 96; ++y)
    for (int x = 0; x < 128; ++x) plane.data<float>()[y * 128 + x] = float(3.0 + 0.01 * x + 0.004 * y);
  Tensor up = harmonic_fill(grid_sparse(plane, 6), HarmonicOptions{}, &st);
  CHECK(st.converged);
  CHECK(st.relative_residual <= 1e-7);
  MESSAGE("harmonic on a plane sampled every 6 px: MAE " << mae_m(up, plane) * 1000 << " mm, "
                                                         << st.iterations << " CG iterations");
  // Interior pixels satisfy the discrete Laplace equation of a plane exactly; the error is the natural
  // Neumann condition between border points (a non-converged or broken solver is off by centimetres).
  CHECK(mae_m(up, plane) < 3e-3);
}

TEST_CASE("IP-Basic: constant depth stays constant; LiDAR-density scene within a bound") {
  Scene sc = make_scene(96, 128);
  Tensor c = Tensor::zeros({96, 128});
  Tensor pts = eval::simulate_lidar_sparse(sc.depth, 24, 0.3, 0.7, 3);
  for (int i = 0; i < 96 * 128; ++i)
    if (pts.data<float>()[i] > 0) c.data<float>()[i] = 2.75f;
  for (const IpBasicOptions& o : {ip_basic_lidar_options(), ip_basic_vio_options()}) {
    Tensor out = ip_basic(c, o);
    double maxerr = 0;
    for (int i = 0; i < 96 * 128; ++i) maxerr = std::max(maxerr, std::fabs(out.data<float>()[i] - 2.75));
    CHECK(maxerr < 1e-4);
  }
  // Scored where the scan lines reach (rows >= 0.3 H), as KITTI's ground truth only covers that part; above
  // it the extension to the top copies each column's top-most point upward by design.
  Tensor out = ip_basic_lidar(pts, sc.image, Tensor());
  Tensor gt_low = sc.depth.clone();
  for (int i = 0; i < int(0.3 * 96) * 128; ++i) gt_low.data<float>()[i] = 0.f;
  auto m = eval::evaluate_depth(out, gt_low, eval::kKittiRange);
  MESSAGE("IP-Basic (LiDAR kernels) on the LiDAR-density scene: MAE " << m.mae << " mm, RMSE " << m.rmse << " mm");
  CHECK(m.mae < 120.0);
  IpBasicOptions faithful = ip_basic_lidar_options();
  faithful.fill_remaining = false;
  Tensor f = ip_basic(pts, faithful);
  CHECK(f.dim(0) == 96);
}

TEST_CASE("image filters on small exact cases") {
  Plane a(5, 7, 0.f);
  a.at(2, 3) = 5.f;
  Plane d = dilate_diamond(a, 2);
  CHECK(d.at(2, 3) == 5.f);
  CHECK(d.at(0, 3) == 5.f);
  CHECK(d.at(1, 2) == 5.f);
  CHECK(d.at(0, 2) == 0.f);  // |dx| + |dy| = 3
  Plane sq = dilate_square(a, 3);
  CHECK(sq.at(1, 2) == 5.f);
  CHECK(sq.at(0, 3) == 0.f);
  CHECK(erode_square(sq, 3).at(2, 3) == 5.f);
  CHECK(erode_square(sq, 3).at(1, 3) == 0.f);
  CHECK(median_filter(a, 3).at(2, 3) == 0.f);
  Plane g = gaussian_blur(Plane(4, 6, 3.f), 5, 0.0);
  for (float v : g.v) CHECK(v == doctest::Approx(3.0).epsilon(1e-6));
  Plane b = bilateral_filter(Plane(4, 6, 2.f), 5, 2.0, 1.5);
  for (float v : b.v) CHECK(v == doctest::Approx(2.0).epsilon(1e-6));
  CHECK_THROWS_AS(dilate_square(a, 4), std::invalid_argument);
}

TEST_CASE("geodesic fill respects a colour edge that the Euclidean nearest point crosses") {
  const int H = 20, W = 40;
  Tensor image = Tensor::zeros({H, W, 3}), sparse = Tensor::zeros({H, W});
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      float* p = image.data<float>() + (std::size_t(y) * W + x) * 3;
      if (x < 20) p[0] = 220.f, p[1] = 30.f, p[2] = 30.f;
      else p[0] = 30.f, p[1] = 30.f, p[2] = 220.f;
    }
  sparse.data<float>()[10 * W + 2] = 1.0f;   // left (red) region
  sparse.data<float>()[10 * W + 24] = 3.0f;  // right (blue) region, 5 px from the edge
  Tensor nn = nearest_fill(sparse, image, Tensor());
  Tensor geo = geodesic_fill(sparse, image, Tensor());
  // Pixel (10, 17): Euclidean nearest is the right point (7 px vs 15 px), geodesically the left one.
  CHECK(nn.data<float>()[10 * W + 17] == 3.0f);
  CHECK(geo.data<float>()[10 * W + 17] < 1.05f);
  CHECK(geo.data<float>()[10 * W + 30] > 2.95f);
  CHECK(geo.data<float>()[10 * W + 2] == 1.0f);
  CHECK_THROWS_AS(geodesic_fill(sparse, Tensor(), Tensor()), std::invalid_argument);  // needs the image
}

TEST_CASE("geodesic fill equals a brute-force k-nearest blend of single-source Dijkstra distances") {
  const int H = 12, W = 15, n = H * W;
  Rng rng(5, stream_id("geo_test"));
  Tensor image = Tensor::empty({H, W, 3}), sparse = Tensor::zeros({H, W});
  for (int i = 0; i < n * 3; ++i) image.data<float>()[i] = float(std::floor(rng.uniform(i) * 256.0));
  std::vector<int> pts = {3, 20, 77, 101, 140, 178};
  for (std::size_t j = 0; j < pts.size(); ++j) sparse.data<float>()[pts[j]] = float(1.0 + 0.5 * j);
  GeodesicOptions o;
  o.k = 3;
  o.guide_sigma = 0.0;
  Tensor out = geodesic_fill(sparse, image, o);
  auto cost = [&](int p, int q) {
    double len = (p / W != q / W && p % W != q % W) ? std::sqrt(2.0) : 1.0, s2 = 0;
    for (int c = 0; c < 3; ++c) {
      double d = double(image.data<float>()[p * 3 + c]) - image.data<float>()[q * 3 + c];
      s2 += d * d;
    }
    return len + o.colour_weight * std::sqrt(s2);
  };
  std::vector<std::vector<double>> g(pts.size(), std::vector<double>(n));
  for (std::size_t j = 0; j < pts.size(); ++j) {  // O(n²) Dijkstra
    std::vector<double>& d = g[j];
    std::vector<bool> done(n, false);
    std::fill(d.begin(), d.end(), 1e300);
    d[pts[j]] = 0;
    for (int it = 0; it < n; ++it) {
      int u = -1;
      for (int v = 0; v < n; ++v)
        if (!done[v] && (u < 0 || d[v] < d[u])) u = v;
      done[u] = true;
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          int y = u / W + dy, x = u % W + dx;
          if ((dx || dy) && y >= 0 && y < H && x >= 0 && x < W) d[y * W + x] = std::min(d[y * W + x], d[u] + cost(u, y * W + x));
        }
    }
  }
  for (int p = 0; p < n; ++p) {
    if (sparse.data<float>()[p] > 0) {
      CHECK(out.data<float>()[p] == sparse.data<float>()[p]);
      continue;
    }
    std::vector<std::pair<double, int>> c;
    for (std::size_t j = 0; j < pts.size(); ++j) c.push_back({g[j][p], int(j)});
    std::sort(c.begin(), c.end());
    double num = 0, den = 0;
    for (int j = 0; j < o.k; ++j) {
      double w = std::exp(-(c[j].first - c[0].first) / o.sigma);
      num += w * sparse.data<float>()[pts[c[j].second]];
      den += w;
    }
    CHECK(out.data<float>()[p] == doctest::Approx(num / den).epsilon(1e-6));
  }
}

TEST_CASE("every teacher on the synthetic scene at VIO density: sanity bounds on MAE") {
  Scene sc = make_scene(96, 128);
  Tensor sparse = eval::simulate_uniform_sparse(sc.depth, 120, 7);  // ~1 % of the pixels
  CHECK(count_sparse_points(sparse) == 120);
  // Baseline: a constant prediction at the median depth (a broken teacher does no better).
  std::vector<double> g = sc.depth.to_vector();
  std::nth_element(g.begin(), g.begin() + g.size() / 2, g.end());
  const double baseline = eval::evaluate_depth(Tensor::full(sc.depth.shape(), g[g.size() / 2]), sc.depth,
                                               eval::kKittiRange).mae;
  MESSAGE("constant-median baseline: MAE " << baseline << " mm");
  const double bounds[] = {280, 450, 270, 80, 450};  // mm: nearest, ip_basic, ip_basic_vio, geodesic, harmonic
  int k = 0;
  for (const TeacherInfo& t : teacher_registry()) {
    Tensor out = t.run(sparse, sc.image, Tensor());
    REQUIRE(out.shape() == sc.depth.shape());
    auto m = eval::evaluate_depth(out, sc.depth, eval::kKittiRange);
    MESSAGE(t.name << ": MAE " << m.mae << " mm, RMSE " << m.rmse << " mm, iMAE " << m.imae << ", iRMSE " << m.irmse);
    CHECK(m.n_nonpositive == 0);
    CHECK(m.mae < bounds[k]);
    CHECK(m.mae < 0.6 * baseline);
    ++k;
  }
}

TEST_CASE("teachers are bitwise identical for 1 and 2 threads") {
  Scene sc = make_scene(64, 80);
  Tensor sparse = eval::simulate_uniform_sparse(sc.depth, 60, 11);
  for (const TeacherInfo& t : teacher_registry()) {
    omp_set_num_threads(1);
    Tensor a = t.run(sparse, sc.image, Tensor());
    omp_set_num_threads(2);
    Tensor b = t.run(sparse, sc.image, Tensor());
    CHECK_MESSAGE(bitwise_equal(a, b), t.name);
  }
}

TEST_CASE("bad inputs are rejected with a clear message") {
  Tensor empty = Tensor::zeros({8, 9});
  for (const TeacherInfo& t : teacher_registry())
    CHECK_THROWS_WITH_AS(t.run(empty, Tensor::zeros({8, 9, 3}), Tensor()), doctest::Contains("no points"),
                         std::invalid_argument);
  Tensor bad = Tensor::zeros({8, 9});
  bad.data<float>()[5] = 1.f;
  bad.data<float>()[7] = std::nanf("");
  CHECK_THROWS_WITH_AS(nearest_fill(bad, Tensor(), Tensor()), doctest::Contains("non-finite"), std::invalid_argument);
  bad.data<float>()[7] = -2.f;
  CHECK_THROWS_WITH_AS(harmonic_fill(bad, Tensor(), Tensor()), doctest::Contains("negative"), std::invalid_argument);
  bad.data<float>()[7] = 0.f;
  CHECK_THROWS_WITH_AS(geodesic_fill(bad, Tensor::zeros({8, 10, 3}), Tensor()), doctest::Contains("image must be"),
                       std::invalid_argument);
  CHECK_THROWS_WITH_AS(ip_basic_vio(bad, Tensor(), Tensor::zeros({2, 3})), doctest::Contains("3x3"),
                       std::invalid_argument);
  CHECK_THROWS_WITH_AS(find_teacher("nlspn"), doctest::Contains("known: nearest"), std::invalid_argument);
  CHECK_THROWS_AS(nearest_fill(Tensor::zeros({8, 9, 1}), Tensor(), Tensor()), std::invalid_argument);
}

TEST_CASE("teacher-output check masks or rejects bad maps") {
  Tensor ref = Tensor::zeros({6, 7});
  ref.data<float>()[3] = 2.f;
  Tensor m = Tensor::full({6, 7}, 2.0);
  m.data<float>()[1] = std::nanf("");
  m.data<float>()[2] = -1.f;
  m.data<float>()[4] = std::numeric_limits<float>::infinity();
  TeacherMapReport r = check_teacher_map(m, 6, 7, "t.png", TeacherMapPolicy::Mask);
  CHECK(r.n_nan == 1);
  CHECK(r.n_negative == 1);
  CHECK(r.n_inf == 1);
  CHECK(m.data<float>()[1] == 0.f);
  CHECK(m.data<float>()[2] == 0.f);
  CHECK(m.data<float>()[4] == 0.f);
  CHECK(r.n_valid == 42 - 3);
  Tensor m2 = Tensor::full({6, 7}, 2.0);
  m2.data<float>()[0] = -1.f;
  CHECK_THROWS_WITH_AS(check_teacher_map(m2, 6, 7, "t.png", TeacherMapPolicy::Reject), doctest::Contains("t.png"),
                       std::runtime_error);
  Tensor z = Tensor::zeros({6, 7});
  CHECK_THROWS_WITH_AS(check_teacher_map(z, 6, 7, "z.png", TeacherMapPolicy::Mask), doctest::Contains("all zero"),
                       std::runtime_error);
  Tensor s = Tensor::full({6, 8}, 1.0);
  CHECK_THROWS_WITH_AS(check_teacher_map(s, 6, 7, "s.png", TeacherMapPolicy::Mask), doctest::Contains("6x7"),
                       std::runtime_error);
}

TEST_CASE("teacher output names follow the reference layout") {
  auto n = teacher_output_names({"data/void/seq_a/sparse_depth/1.png", "data/void/seq_b/sparse_depth/2.png"});
  REQUIRE(n.size() == 2);
  CHECK(n[0] == "seq_a/1.png");
  CHECK(n[1] == "seq_b/2.png");
  auto k = teacher_output_names({"/k/drive_1/proj_depth/velodyne_raw/image_02/5.png",
                                 "/k/drive_1/proj_depth/velodyne_raw/image_03/5.png"});
  CHECK(k[0] == "image_02/5.png");
  CHECK(teacher_output_names({"a/x.png"})[0] == "x.png");
  CHECK_THROWS_WITH_AS(teacher_output_names({"a/sparse_depth/1.png", "a/1.png"}), doctest::Contains("same output name"),
                       std::runtime_error);
}

TEST_CASE("teachers on the shared real frames (simulated VIO corners)") {
  namespace fs = std::filesystem;
  const fs::path dir = fs::path(MONDI_RGBD_SAMPLES_DIR) / "sun3d-studyroom";
  if (!fs::exists(dir / "frame-000116.depth.png")) {
    MESSAGE("skipped: " << dir.string() << " not found (configure with -DMONDI_RGBD_SAMPLES_DIR=<folder>)");
    return;
  }
  // Half resolution (every second pixel) keeps the test fast; 400 corners ≈ 0.5 % density.
  Tensor gt_full = read_depth_image((dir / "frame-000116.depth.png").string(), 1000.0);
  Tensor im_full = read_rgb_image((dir / "frame-000116.color.png").string());
  const int H = int(gt_full.dim(0)) / 2, W = int(gt_full.dim(1)) / 2;
  Tensor gt = Tensor::empty({H, W}), image = Tensor::empty({H, W, 3});
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      gt.data<float>()[y * W + x] = gt_full.data<float>()[(2 * y) * (2 * W) + 2 * x];
      for (int c = 0; c < 3; ++c)
        image.data<float>()[(y * W + x) * 3 + c] = im_full.data<float>()[((2 * y) * (2 * W) + 2 * x) * 3 + c];
    }
  Tensor sparse = data::corner_sparse_depth(image, gt, {.n_points = 400, .min_distance = 3});
  const int64_t n = count_sparse_points(sparse);
  MESSAGE("sun3d frame 116 at 320x240: " << n << " corner points");
  CHECK(n > 300);
  std::vector<double> g;
  for (double v : gt.to_vector())
    if (v > 0.2 && v < 10.0) g.push_back(v);
  std::nth_element(g.begin(), g.begin() + g.size() / 2, g.end());
  const double baseline =
      eval::evaluate_depth(Tensor::full(gt.shape(), g[g.size() / 2]), gt, eval::EvalRange{0.2, 10.0}).mae;
  MESSAGE("constant-median baseline: MAE " << baseline << " mm");
  for (const TeacherInfo& t : teacher_registry()) {
    Tensor out = t.run(sparse, image, Tensor());
    auto m = eval::evaluate_depth(out, gt, eval::EvalRange{0.2, 10.0});
    MESSAGE(t.name << ": MAE " << m.mae << " mm, RMSE " << m.rmse << " mm, iMAE " << m.imae << ", iRMSE " << m.irmse);
    CHECK(m.n_nonpositive == 0);
    CHECK(m.mae < 0.5 * baseline);
  }
}
