// Geometry ops through the autograd tape: float64 gradient checks (central differences, random
// projection), float32 ops against the float64 ops, shape errors.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <utility>
#include <vector>
#include <stdexcept>

#include "engine/gradcheck.h"
#include "engine/ops_geometry.h"
#include "tests/cases/geometry_cases.h"

using namespace mondi;

namespace {

void expect_ok(const GradcheckResult& r, const char* what, double tol = 1e-6) {
  INFO(what << ": max rel err " << r.max_rel_err << " (" << r.worst << ")");
  CHECK(r.accumulates);
  CHECK(r.max_rel_err <= tol);
}

Tensor intrinsics(int N, int H, int W) {
  Tensor K = Tensor::zeros({N, 3, 3}, DType::F64);
  for (int n = 0; n < N; ++n) {
    double* k = K.data<double>() + 9 * n;
    k[0] = 0.9 * W + n, k[1] = 0.3, k[2] = 0.5 * W - 0.2 * n, k[4] = 0.95 * W, k[5] = 0.45 * H + 0.1 * n, k[8] = 1;
  }
  return K;
}

// Pixel coordinates over [−m, size−1+m], kept ≥ 0.05 away from integer grid lines (where the bilinear
// map has kinks).
Tensor coords(int N, int Ho, int Wo, int H, int W, uint64_t seed, double m) {
  Tensor c = random_tensor({N, Ho, Wo, 2}, seed, 0, 1);
  double* p = c.data<double>();
  for (int64_t i = 0; i < c.numel(); ++i) {
    const int size = i % 2 == 0 ? W : H;
    double x = -m + p[i] * (size - 1 + 2 * m);
    const double f = x - std::floor(x);
    if (f < 0.05) x += 0.1;
    if (f > 0.95) x -= 0.1;
    p[i] = x;
  }
  return c;
}

}  // namespace

TEST_CASE("gradcheck: backproject and Rodrigues pose") {
  Tensor K = intrinsics(2, 5, 7);
  expect_ok(gradcheck([&](auto& v) { return backproject(v[0], K); }, {random_tensor({2, 5, 7, 1}, 1, 0.5, 4)}),
            "backproject");
  expect_ok(gradcheck([](auto& v) { return pose_from_axis_angle(v[0]); }, {random_tensor({3, 6}, 2, -0.5, 0.5)}, 1e-7),
            "pose_from_axis_angle", 1e-5);
}

TEST_CASE("gradcheck: rigid reprojection coordinates to depth, 4×4 pose and the 6-vector pose") {
  const int N = 2, H = 5, W = 7;
  Tensor K = intrinsics(N, H, W);
  Tensor depth = random_tensor({N, H, W, 1}, 3, 1, 5);
  Tensor v = random_tensor({N, 6}, 4, -0.2, 0.2);
  Tensor T = pose_from_axis_angle(Var(v)).value().clone();
  expect_ok(gradcheck([&](auto& x) { return reproject_coords(x[0], K, x[1]); }, {depth, T}), "reproject depth+pose");
  expect_ok(gradcheck([&](auto& x) { return reproject_coords(x[0], K, pose_from_axis_angle(x[1])); }, {depth, v}, 1e-7),
            "reproject depth + axis-angle", 1e-5);
}

TEST_CASE("gradcheck: stereo coordinates") {
  Tensor fb = Tensor::from({2}, std::vector<double>{3.0, 7.5});
  expect_ok(gradcheck([&](auto& x) { return stereo_coords(x[0], fb); }, {random_tensor({2, 4, 6, 1}, 5, 0.5, 5)}),
            "stereo_coords");
}

TEST_CASE("gradcheck: grid sample (image and coordinates, border and zeros, clamped and outside samples)") {
  for (auto pad : {kernels::Padding::Border, kernels::Padding::Zeros})
    for (const cases::GridSampleCase& c : cases::grid_sample_cases(cases::kGridGradCheck)) {
      const int C = c.C;
      Tensor img = random_tensor({c.N, c.H, c.W, C}, 6 + C, -1, 1);
      Tensor xy = coords(c.N, c.Ho, c.Wo, c.H, c.W, 7 + C, 1.5);
      expect_ok(gradcheck([pad](auto& x) { return grid_sample(x[0], x[1], pad); }, {img, xy}),
                pad == kernels::Padding::Border ? "grid_sample border" : "grid_sample zeros");
    }
}

TEST_CASE("gradcheck: full temporal reconstruction chain (depth, pose vector -> warped image)") {
  const int N = 2, H = 6, W = 8;
  Tensor K = intrinsics(N, H, W);
  Tensor src = random_tensor({N, H, W, 3}, 8, 0, 1);
  Tensor depth = random_tensor({N, H, W, 1}, 9, 2, 6);
  Tensor v = random_tensor({N, 6}, 10, -0.05, 0.05);
  expect_ok(gradcheck(
                [&](auto& x) {
                  Var c = reproject_coords(x[0], K, pose_from_axis_angle(x[1]));
                  return grid_sample(constant(src), c);
                },
                {depth, v}, 1e-7),
            "reconstruction chain", 1e-4);
}

TEST_CASE("float32 ops agree with the float64 (reference-kernel) ops; shape errors name the op") {
  const int N = 2, H = 9, W = 11;
  Tensor K = intrinsics(N, H, W);
  Tensor depth = random_tensor({N, H, W, 1}, 11, 1, 8);
  Tensor v = random_tensor({N, 6}, 12, -0.1, 0.1);
  Tensor img = random_tensor({N, H, W, 3}, 13, 0, 1);
  auto run = [&](DType dt) {
    Var d(depth.to(dt), true), p(v.to(dt), true), im(img.to(dt), true);
    Var out = grid_sample(im, reproject_coords(d, K, pose_from_axis_angle(p)));
    backward(out, random_tensor(out.shape(), 14, -1, 1, dt));
    return std::vector<Tensor>{out.value().to(DType::F64), d.grad().to(DType::F64), p.grad().to(DType::F64),
                               im.grad().to(DType::F64)};
  };
  auto a = run(DType::F32), b = run(DType::F64);
  const double tol[4] = {1e-5, 1e-3, 1e-3, 1e-4};  // depth/pose gradients see the image's slopes
  for (int k = 0; k < 4; ++k) {
    auto x = a[k].to_vector(), y = b[k].to_vector();
    double m = 0, s = 1e-12;
    for (size_t i = 0; i < x.size(); ++i) m = std::max(m, std::fabs(x[i] - y[i])), s = std::max(s, std::fabs(y[i]));
    INFO("output " << k << ": max abs diff " << m << " of scale " << s);
    CHECK(m <= tol[k] * std::max(1.0, s));
  }

  Tensor bad_depth = Tensor::zeros({N, H, W, 2}, DType::F64);
  CHECK_THROWS_WITH_AS(reproject_coords(Var(bad_depth), K, Var(Tensor::zeros({N, 4, 4}, DType::F64))),
                       doctest::Contains("reproject_coords"), std::invalid_argument);
  CHECK_THROWS_WITH_AS(grid_sample(Var(img), Var(Tensor::zeros({N, 3, 3, 3}, DType::F64))),
                       doctest::Contains("grid_sample"), std::invalid_argument);
  CHECK_THROWS_AS(backproject(Var(depth), Tensor::zeros({1, 3, 3}, DType::F64)), std::invalid_argument);

  Tensor xy = Tensor::from({1, 1, 3, 2}, std::vector<double>{0, 0, 10, 8, 10.01, 3});
  CHECK(sample_validity(xy, 9, 11).to_vector() == std::vector<double>{1, 1, 0});
  Tensor Kl = intrinsics_for_level(K, 2, 448, 576, 112, 144, 224, 288, true);
  CHECK(Kl.at({0, 0, 0}) == K.at({0, 0, 0}) * 0.5);
  CHECK(Kl.at({0, 0, 1}) == K.at({0, 0, 1}));
  Tensor X = camera_coords(K, N, 3, 4);
  CHECK(X.at({1, 2, 3, 2}) == doctest::Approx(1.0));
}

// The KB layers' camera coordinates X = K_l⁻¹[u v 1]ᵀ at each encoder level (the corrected default
// and the reference's level-1 scale), against the closed-form inverse of a pinhole K with skew:
//   X = ((u − cx − s·(v − cy)/fy) / fx, (v − cy) / fy, 1),  fx, cx scaled by w_l/W and fy, cy by h_l/H.
TEST_CASE("per-level camera coordinates against the closed-form pinhole inverse") {
  for (auto [H, W] : {std::pair{448, 576}, std::pair{375, 1241}}) {
    const int N = 2;
    Tensor K = intrinsics(N, H, W);
    std::vector<std::pair<int, int>> sizes = {{H, W}};
    for (int l = 1; l <= 5; ++l) sizes.push_back({(sizes.back().first + 1) / 2, (sizes.back().second + 1) / 2});
    const auto [h1, w1] = sizes[1];
    for (bool bug : {false, true})
      for (int l = 0; l <= 5; ++l) {
        const auto [h, w] = sizes[l];
        Tensor Kl = intrinsics_for_level(K, l, H, W, h, w, h1, w1, bug);
        Tensor X = camera_coords(Kl, N, h, w);
        Tensor Xf = camera_coords(intrinsics_for_level(K.to(DType::F32), l, H, W, h, w, h1, w1, bug), N, h, w);
        const double sx = l == 0 ? 1.0 : bug ? double(w1) / W : double(w) / W;
        const double sy = l == 0 ? 1.0 : bug ? double(h1) / H : double(h) / H;
        double worst = 0, worst_f = 0;
        for (int n = 0; n < N; ++n) {
          const double* k = K.data<double>() + 9 * n;
          const double fx = k[0] * sx, s = k[1], cx = k[2] * sx, fy = k[4] * sy, cy = k[5] * sy;
          for (int v = 0; v < h; v += 7)
            for (int u = 0; u < w; u += 5) {
              const double e[3] = {(u - cx - s * (v - cy) / fy) / fx, (v - cy) / fy, 1.0};
              for (int c = 0; c < 3; ++c) {
                worst = std::max(worst, std::fabs(X.at({n, v, u, c}) - e[c]));
                worst_f = std::max(worst_f, std::fabs(Xf.at({n, v, u, c}) - e[c]));
              }
            }
        }
        INFO("H×W " << H << "×" << W << " level " << l << (bug ? " (reference bug)" : ""));
        CHECK(worst <= 1e-12);
        CHECK(worst_f <= 1e-5);
      }
  }
  Tensor S = Tensor::from({1, 3, 3}, std::vector<float>{1, 2, 3, 2, 4, 6, 0, 0, 1});
  CHECK_THROWS_WITH_AS(camera_coords(S, 1, 2, 2), doctest::Contains("sample 0"), std::invalid_argument);
  Tensor Nan = Tensor::from({1, 3, 3}, std::vector<float>{NAN, 0, 1, 0, 1, 1, 0, 0, 1});
  CHECK_THROWS_AS(camera_coords(Nan, 1, 2, 2), std::invalid_argument);
}
