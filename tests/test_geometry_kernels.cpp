// Geometry kernels: backprojection, Rodrigues, rigid / stereo reprojection, bilinear warping.
// Fast kernels against their references (random odd shapes, C = 1/3/5), exact small cases, thread
// determinism, and float64 gradient checks of the reference kernels against central differences.
#include <doctest/doctest.h>
#include <omp.h>

#include <cmath>
#include <functional>
#include <stdexcept>
#include <vector>

#include "engine/rng.h"
#include "kernels/backproject.h"
#include "kernels/grid_sample.h"
#include "kernels/reproject.h"
#include "tests/cases/geometry_cases.h"

using namespace mondi;
using namespace mondi::kernels;

namespace {

std::vector<double> uniform(size_t n, uint64_t seed, double lo, double hi) {
  Rng rng(seed, stream_id("geometry-test"));
  std::vector<double> v(n);
  for (size_t i = 0; i < n; ++i) v[i] = rng.uniform(i, lo, hi);
  return v;
}
std::vector<float> to_float(const std::vector<double>& v) { return std::vector<float>(v.begin(), v.end()); }
std::vector<double> to_double(const std::vector<float>& v) { return std::vector<double>(v.begin(), v.end()); }

// Intrinsics with skew and a non-trivial last row would be unusual; a plausible pinhole with skew.
std::vector<double> intrinsics(int N, int H, int W, uint64_t seed) {
  auto r = uniform(size_t(N) * 5, seed, -1, 1);
  std::vector<double> K(9 * N, 0.0);
  for (int n = 0; n < N; ++n) {
    double* k = K.data() + 9 * n;
    k[0] = W * (0.9 + 0.2 * r[5 * n]);
    k[1] = 0.5 * r[5 * n + 1];
    k[2] = 0.5 * W + 0.1 * W * r[5 * n + 2];
    k[4] = W * (0.9 + 0.2 * r[5 * n + 3]);
    k[5] = 0.5 * H + 0.1 * H * r[5 * n + 4];
    k[8] = 1;
  }
  return K;
}

// Poses with small rotations and translations (axis-angle + translation → 4×4).
std::vector<double> poses(int N, uint64_t seed, double rot = 0.05, double trans = 0.1) {
  auto v = uniform(size_t(N) * 6, seed, -1, 1);
  for (int n = 0; n < N; ++n)
    for (int j = 0; j < 6; ++j) v[6 * n + j] *= j < 3 ? rot : trans;
  std::vector<double> P(16 * N);
  pose_from_axis_angle(N, v.data(), P.data());
  return P;
}

double max_abs_diff(const std::vector<double>& a, const std::vector<double>& b) {
  REQUIRE(a.size() == b.size());
  double m = 0;
  for (size_t i = 0; i < a.size(); ++i) m = std::max(m, std::fabs(a[i] - b[i]));
  return m;
}
double max_abs(const std::vector<double>& a) {
  double m = 0;
  for (double x : a) m = std::max(m, std::fabs(x));
  return m;
}

// Central differences of L(x) = Σ r·f(x) with respect to x, compared with `analytic`.
void check_gradient(const std::function<std::vector<double>(const std::vector<double>&)>& f, std::vector<double> x,
                    const std::vector<double>& r, const std::vector<double>& analytic, const char* what,
                    double h = 1e-6, double tol = 1e-6) {
  REQUIRE(analytic.size() == x.size());
  auto loss = [&](const std::vector<double>& xx) {
    auto y = f(xx);
    REQUIRE(y.size() == r.size());
    double s = 0;
    for (size_t i = 0; i < y.size(); ++i) s += r[i] * y[i];
    return s;
  };
  double worst = 0;
  size_t worst_i = 0;
  const double scale = std::max(1.0, max_abs(analytic));
  for (size_t i = 0; i < x.size(); ++i) {
    const double x0 = x[i];
    x[i] = x0 + h;
    const double lp = loss(x);
    x[i] = x0 - h;
    const double lm = loss(x);
    x[i] = x0;
    const double num = (lp - lm) / (2 * h);
    const double err = std::fabs(num - analytic[i]) / std::max({1e-3 * scale, std::fabs(num), std::fabs(analytic[i])});
    if (err > worst) worst = err, worst_i = i;
  }
  INFO(what << ": worst relative error " << worst << " at element " << worst_i << " (analytic " << analytic[worst_i]
            << ")");
  CHECK(worst <= tol);
}

template <class F> void with_threads(int n, F f) {
  const int prev = omp_get_max_threads();
  omp_set_num_threads(n);
  f();
  omp_set_num_threads(prev);
}

}  // namespace

// ---------------------------------------------------------------------------------------------
TEST_CASE("backprojection: pinhole camera coordinates, fast equals reference, gradient to depth") {
  const int N = 2, h = 7, w = 9;
  std::vector<float> K = {4, 0, 2, 0, 2, 3, 0, 0, 1, 8, 0, 4, 0, 4, 1, 0, 0, 1};
  std::vector<float> X(N * h * w * 3);
  camera_coords(N, h, w, K.data(), X.data());
  for (int n = 0; n < N; ++n)
    for (int v = 0; v < h; ++v)
      for (int u = 0; u < w; ++u) {
        const float* x = X.data() + ((n * h + v) * w + u) * 3;
        const float* k = K.data() + 9 * n;
        CHECK(x[0] == doctest::Approx((u - k[2]) / k[0]).epsilon(1e-6));
        CHECK(x[1] == doctest::Approx((v - k[5]) / k[4]).epsilon(1e-6));
        CHECK(x[2] == 1.0f);
      }

  for (const cases::PixelGridCase& c : cases::pixel_grid_cases(cases::kPixelTest)) {
    const int Nn = c.N, Hh = c.H, Ww = c.W;
    auto Kd = intrinsics(Nn, Hh, Ww, 5);
    auto Kf = to_float(Kd);
    auto z = to_float(uniform(Nn * Hh * Ww, 6, 0.5, 10));
    std::vector<float> a(Nn * Hh * Ww * 3), b(a.size()), ga(z.size(), 0.5f), gb(z.size(), 0.5f);
    backproject(Nn, Hh, Ww, Kf.data(), z.data(), a.data());
    backproject_ref(Nn, Hh, Ww, Kf.data(), z.data(), b.data());
    CHECK(a == b);
    auto dxyz = to_float(uniform(a.size(), 7, -1, 1));
    backproject_backward(Nn, Hh, Ww, Kf.data(), dxyz.data(), ga.data());
    backproject_backward_ref(Nn, Hh, Ww, Kf.data(), dxyz.data(), gb.data());
    CHECK(max_abs_diff(to_double(ga), to_double(gb)) <= 1e-5);
  }

  auto Kd = intrinsics(2, h, w, 8);
  auto z = uniform(N * h * w, 9, 0.5, 3);
  auto r = uniform(N * h * w * 3, 10, -1, 1);
  std::vector<double> dz(z.size(), 0.0);
  backproject_backward_ref(N, h, w, Kd.data(), r.data(), dz.data());
  check_gradient(
      [&](const std::vector<double>& zz) {
        std::vector<double> y(r.size());
        backproject_ref(N, h, w, Kd.data(), zz.data(), y.data());
        return y;
      },
      z, r, dz, "backproject dz");

  std::vector<float> singular = {1, 2, 3, 2, 4, 6, 0, 0, 1};
  CHECK_THROWS_AS(camera_coords(1, 2, 2, singular.data(), X.data()), std::invalid_argument);
}

TEST_CASE("intrinsics scaling per level: correct default and the reference's level-1 bug") {
  // 448×576 input; levels 1..3 at 224×288, 112×144, 56×72.
  auto s2 = intrinsics_scale(2, 448, 576, 112, 144, 224, 288);
  CHECK(s2.sx == 0.25);
  CHECK(s2.sy == 0.25);
  auto b2 = intrinsics_scale(2, 448, 576, 112, 144, 224, 288, true);
  CHECK(b2.sx == 0.5);
  CHECK(b2.sy == 0.5);
  auto b0 = intrinsics_scale(0, 448, 576, 448, 576, 224, 288, true);
  CHECK(b0.sx == 1.0);
  // Odd size: level 1 is ⌈H/2⌉ × ⌈W/2⌉.
  auto b3 = intrinsics_scale(3, 375, 1241, 47, 156, 188, 621, true);
  CHECK(b3.sx == 621.0 / 1241);
  CHECK(b3.sy == 188.0 / 375);
  std::vector<double> K = {500, 0.5, 320, 0, 400, 240, 0, 0, 1}, Ks(9);
  scale_intrinsics(1, K.data(), IntrinsicsScale{0.5, 0.25}, Ks.data());
  CHECK(Ks == std::vector<double>{250, 0.5, 160, 0, 100, 60, 0, 0, 1});
  CHECK_THROWS_AS(intrinsics_scale(1, 0, 5, 1, 1, 1, 1), std::invalid_argument);
}

// ---------------------------------------------------------------------------------------------
TEST_CASE("Rodrigues: identity, rotation about z, orthonormality, gradient") {
  std::vector<double> v0(6, 0.0), P(16);
  pose_from_axis_angle(1, v0.data(), P.data());
  for (int i = 0; i < 16; ++i) CHECK(P[i] == (i % 5 == 0 ? 1.0 : 0.0));

  const double th = 0.3;
  std::vector<double> vz = {0, 0, th, 1, 2, 3};
  pose_from_axis_angle(1, vz.data(), P.data());
  const double c = std::cos(th), s = std::sin(th);
  const double a = th / (th + 1e-7);  // the reference's axis is r/(θ+1e-7), not exactly unit
  CHECK(P[0] == doctest::Approx(c).epsilon(1e-12));
  CHECK(P[1] == doctest::Approx(-a * s).epsilon(1e-12));
  CHECK(P[4] == doctest::Approx(a * s).epsilon(1e-12));
  CHECK(P[10] == doctest::Approx(a * a * (1 - c) + c).epsilon(1e-12));
  CHECK(P[3] == 1.0);
  CHECK(P[7] == 2.0);
  CHECK(P[11] == 3.0);
  CHECK(P[15] == 1.0);

  auto v = uniform(6 * 4, 11, -1, 1);
  v[6] = 1e-3, v[7] = -2e-3, v[8] = 5e-4;  // a small rotation
  std::vector<double> Ps(16 * 4);
  pose_from_axis_angle(4, v.data(), Ps.data());
  for (int n = 0; n < 4; ++n) {
    const double* R = Ps.data() + 16 * n;
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) {
        double d = 0;
        for (int k = 0; k < 3; ++k) d += R[4 * k + i] * R[4 * k + j];
        CHECK(d == doctest::Approx(i == j ? 1.0 : 0.0).epsilon(1e-6));  // a is unit up to 1e-7/θ
      }
  }
  auto r = uniform(16 * 4, 12, -1, 1);
  std::vector<double> dv(v.size(), 0.0);
  pose_from_axis_angle_backward(4, v.data(), r.data(), dv.data());
  check_gradient(
      [&](const std::vector<double>& vv) {
        std::vector<double> y(16 * 4);
        pose_from_axis_angle(4, vv.data(), y.data());
        return y;
      },
      v, r, dv, "Rodrigues dv", 1e-7, 1e-5);

  // At r = 0 exactly both paths vanish, as in PyTorch's autograd: sinθ = 0 kills the axis path and
  // d‖r‖/dr is taken as 0. Translation gradients pass straight through.
  std::vector<double> dz(6, 0.0), Gz(16, 0.0);
  Gz[1] = 1, Gz[3] = 2, Gz[7] = 3, Gz[11] = 4;
  pose_from_axis_angle_backward(1, v0.data(), Gz.data(), dz.data());
  CHECK(dz == std::vector<double>{0, 0, 0, 2, 3, 4});
}

// ---------------------------------------------------------------------------------------------
TEST_CASE("rigid reprojection: identity pose gives the pixel grid, translation gives the disparity shift") {
  const int N = 2, H = 7, W = 9;
  auto Kd = intrinsics(N, H, W, 13);
  auto Kf = to_float(Kd);
  auto d = to_float(uniform(N * H * W, 14, 1, 20));
  std::vector<float> I(16 * N, 0.f);
  for (int n = 0; n < N; ++n)
    for (int i = 0; i < 4; ++i) I[16 * n + 5 * i] = 1;
  std::vector<float> xy(N * H * W * 2);
  reproject(N, H, W, d.data(), Kf.data(), I.data(), xy.data());
  for (int n = 0; n < N; ++n)
    for (int v = 0; v < H; ++v)
      for (int u = 0; u < W; ++u) {
        const int64_t p = (int64_t(n) * H + v) * W + u;
        CHECK(xy[2 * p] == doctest::Approx(u).epsilon(1e-5).scale(1));
        CHECK(xy[2 * p + 1] == doctest::Approx(v).epsilon(1e-5).scale(1));
      }
  // Translation (tx, 0, 0), zero-skew K, constant depth D: x' = u + fx·tx/D exactly in exact arithmetic.
  std::vector<double> K0 = {6, 0, 4, 0, 5, 3, 0, 0, 1};
  std::vector<double> T0 = {1, 0, 0, 0.5, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};
  std::vector<double> D(H * W, 2.0), c(H * W * 2);
  reproject_ref(1, H, W, D.data(), K0.data(), T0.data(), c.data());
  for (int v = 0; v < H; ++v)
    for (int u = 0; u < W; ++u) {
      CHECK(c[2 * (v * W + u)] == doctest::Approx(u + 6 * 0.5 / 2).epsilon(1e-7));  // up to the 1e-7 guard
      CHECK(c[2 * (v * W + u) + 1] == doctest::Approx(v).epsilon(1e-7));
    }
}

TEST_CASE("rigid reprojection: fast versus reference on random shapes, thread determinism, gradients") {
  for (const cases::PixelGridCase& c : cases::pixel_grid_cases(cases::kPixelTest)) {
    const int N = c.N, H = c.H, W = c.W;
    auto Kd = intrinsics(N, H, W, 15 + H);
    auto Pd = poses(N, 16 + W);
    auto dd = uniform(N * H * W, 17, 1, 20);
    auto Kf = to_float(Kd), Pf = to_float(Pd), df = to_float(dd);
    std::vector<float> a(N * H * W * 2);
    std::vector<double> b(a.size());
    reproject(N, H, W, df.data(), Kf.data(), Pf.data(), a.data());
    reproject_ref(N, H, W, to_double(df).data(), to_double(Kf).data(), to_double(Pf).data(), b.data());
    CHECK(max_abs_diff(to_double(a), b) <= 2e-4 * std::max(1.0, max_abs(b)) / 10);

    auto e = uniform(a.size(), 18, -1, 1);
    auto ef = to_float(e);
    std::vector<float> gd(dd.size(), 0.25f), gT(16 * N, 0.5f);
    std::vector<double> gd_ref(dd.size(), 0.25), gT_ref(16 * N, 0.5);
    reproject_backward(N, H, W, df.data(), Kf.data(), Pf.data(), ef.data(), gd.data(), gT.data());
    reproject_backward_ref(N, H, W, to_double(df).data(), to_double(Kf).data(), to_double(Pf).data(),
                           to_double(ef).data(), gd_ref.data(), gT_ref.data());
    CHECK(max_abs_diff(to_double(gd), gd_ref) <= 1e-4 * std::max(1.0, max_abs(gd_ref)));
    CHECK(max_abs_diff(to_double(gT), gT_ref) <= 1e-4 * std::max(1.0, max_abs(gT_ref)));
    for (int n = 0; n < N; ++n)
      for (int j = 12; j < 16; ++j) CHECK(gT[16 * n + j] == 0.5f);  // row 3 untouched

    std::vector<float> a1(a.size()), gd1(dd.size(), 0.f), gT1(16 * N, 0.f), gd2(gd1), gT2(gT1);
    with_threads(1, [&] {
      reproject(N, H, W, df.data(), Kf.data(), Pf.data(), a1.data());
      reproject_backward(N, H, W, df.data(), Kf.data(), Pf.data(), ef.data(), gd1.data(), gT1.data());
    });
    with_threads(2, [&] { reproject_backward(N, H, W, df.data(), Kf.data(), Pf.data(), ef.data(), gd2.data(), gT2.data()); });
    CHECK(a1 == a);
    CHECK(gd1 == gd2);
    CHECK(gT1 == gT2);
    // Either output may be skipped without changing the other.
    std::vector<float> gd3(dd.size(), 0.f), gT3(16 * N, 0.f);
    reproject_backward(N, H, W, df.data(), Kf.data(), Pf.data(), ef.data(), gd3.data(), nullptr);
    reproject_backward(N, H, W, df.data(), Kf.data(), Pf.data(), ef.data(), nullptr, gT3.data());
    CHECK(gd3 == gd2);
    CHECK(gT3 == gT2);
  }

  const int N = 2, H = 5, W = 7;
  auto K = intrinsics(N, H, W, 19);
  auto P = poses(N, 20, 0.2, 0.5);
  auto d = uniform(N * H * W, 21, 1, 5);
  auto r = uniform(N * H * W * 2, 22, -1, 1);
  std::vector<double> gd(d.size(), 0.0), gT(16 * N, 0.0);
  reproject_backward_ref(N, H, W, d.data(), K.data(), P.data(), r.data(), gd.data(), gT.data());
  check_gradient(
      [&](const std::vector<double>& x) {
        std::vector<double> y(r.size());
        reproject_ref(N, H, W, x.data(), K.data(), P.data(), y.data());
        return y;
      },
      d, r, gd, "reproject d(depth)");
  // The pose gradient is defined for the 3×4 block; row 3 of the 4×4 is not an input of the map.
  auto f_pose = [&](const std::vector<double>& x) {
    std::vector<double> y(r.size());
    reproject_ref(N, H, W, d.data(), K.data(), x.data(), y.data());
    return y;
  };
  std::vector<double> gT_top(gT);
  for (int n = 0; n < N; ++n)
    for (int j = 12; j < 16; ++j) gT_top[16 * n + j] = 0;
  check_gradient(f_pose, P, r, gT_top, "reproject d(pose)");

  // Through Rodrigues: d/d(r, t).
  auto v = uniform(6 * N, 23, -0.2, 0.2);
  std::vector<double> Pv(16 * N), gTv(16 * N, 0.0), gv(6 * N, 0.0);
  pose_from_axis_angle(N, v.data(), Pv.data());
  reproject_backward_ref<double>(N, H, W, d.data(), K.data(), Pv.data(), r.data(), nullptr, gTv.data());
  pose_from_axis_angle_backward(N, v.data(), gTv.data(), gv.data());
  check_gradient(
      [&](const std::vector<double>& x) {
        std::vector<double> T(16 * N), y(r.size());
        pose_from_axis_angle(N, x.data(), T.data());
        reproject_ref(N, H, W, d.data(), K.data(), T.data(), y.data());
        return y;
      },
      v, r, gv, "reproject d(axis-angle, translation)", 1e-7, 1e-5);
}

TEST_CASE("stereo coordinates: shift −fb/d·(W−1)/W, guard for d ≤ 0, gradient") {
  const int N = 2, H = 3, W = 9;
  std::vector<float> d(N * H * W, 4.0f), fb = {2.0f, 8.0f}, xy(N * H * W * 2);
  d[5] = 0.0f;
  d[6] = -1.0f;
  stereo_coords(N, H, W, d.data(), fb.data(), xy.data());
  for (int n = 0; n < N; ++n)
    for (int v = 0; v < H; ++v)
      for (int u = 0; u < W; ++u) {
        const int p = (n * H + v) * W + u;
        const float expect = (p == 5 || p == 6) ? -2.0f : float(u) - fb[n] / 4.0f * (W - 1) / W;
        CHECK(xy[2 * p] == doctest::Approx(expect).epsilon(1e-6));
        CHECK(xy[2 * p + 1] == float(v));
      }
  std::vector<float> g(d.size(), 0.f), dc(xy.size(), 1.f);
  stereo_coords_backward(N, H, W, d.data(), fb.data(), dc.data(), g.data());
  CHECK(g[5] == 0.0f);
  CHECK(g[6] == 0.0f);
  CHECK(g[0] == doctest::Approx(2.0 * 8 / 9 / 16).epsilon(1e-6));

  for (const cases::PixelGridCase& c : cases::pixel_grid_cases(cases::kPixelTest)) {
    const int NN = c.N, HH = c.H, WW = c.W;
    auto df = to_float(uniform(NN * HH * WW, 24, 0.5, 30));
    auto fbf = to_float(uniform(NN, 25, 100, 400));
    std::vector<float> a(NN * HH * WW * 2), b(a.size());
    stereo_coords(NN, HH, WW, df.data(), fbf.data(), a.data());
    stereo_coords_ref(NN, HH, WW, df.data(), fbf.data(), b.data());
    CHECK(a == b);
    auto e = to_float(uniform(a.size(), 26, -1, 1));
    std::vector<float> ga(df.size(), 0.f), gb(df.size(), 0.f);
    stereo_coords_backward(NN, HH, WW, df.data(), fbf.data(), e.data(), ga.data());
    stereo_coords_backward_ref(NN, HH, WW, df.data(), fbf.data(), e.data(), gb.data());
    CHECK(ga == gb);
  }

  auto dd = uniform(N * H * W, 27, 0.5, 3);
  std::vector<double> fbd = {2.0, 5.0};
  auto r = uniform(N * H * W * 2, 28, -1, 1);
  std::vector<double> gd(dd.size(), 0.0);
  stereo_coords_backward_ref(N, H, W, dd.data(), fbd.data(), r.data(), gd.data());
  check_gradient(
      [&](const std::vector<double>& x) {
        std::vector<double> y(r.size());
        stereo_coords_ref(N, H, W, x.data(), fbd.data(), y.data());
        return y;
      },
      dd, r, gd, "stereo d(depth)");
}

// ---------------------------------------------------------------------------------------------
namespace {

// Coordinates over [−margin, size−1+margin], a few exactly on the grid / boundary.
std::vector<double> sample_coords(int N, int Ho, int Wo, int H, int W, uint64_t seed, double margin) {
  auto c = uniform(size_t(N) * Ho * Wo * 2, seed, 0, 1);
  for (size_t i = 0; i < c.size(); i += 2) {
    c[i] = -margin + c[i] * (W - 1 + 2 * margin);
    c[i + 1] = -margin + c[i + 1] * (H - 1 + 2 * margin);
  }
  if (c.size() >= 16) {
    c[0] = 0, c[1] = 0;                   // exactly the corner
    c[2] = W - 1, c[3] = H - 1;           // exactly the opposite corner
    c[4] = 2, c[5] = 1;                   // exactly on a pixel
    c[6] = -1, c[7] = 0.5;                // exactly one pixel left (zeros: ne corner only)
    c[8] = W - 1, c[9] = 0.25;            // exactly on the right border
    c[10] = 1.5, c[11] = H + 3.0;         // far below
    c[12] = std::nan(""), c[13] = 1.0;    // not a number
    c[14] = -1e30, c[15] = 1e30;          // huge
  }
  return c;
}

// Keeps gradient-check points away from the grid lines and the borders' kinks.
std::vector<double> smooth_coords(int N, int Ho, int Wo, int H, int W, uint64_t seed, double margin) {
  auto c = sample_coords(N, Ho, Wo, H, W, seed, margin);
  for (size_t i = 0; i < c.size(); ++i) {
    if (!std::isfinite(c[i]) || std::fabs(c[i]) > 1e3) c[i] = 0.37 + double(i % 3);
    const double f = c[i] - std::floor(c[i]);
    if (f < 0.05) c[i] += 0.1;
    if (f > 0.95) c[i] -= 0.1;
  }
  return c;
}

}  // namespace

TEST_CASE("grid sample: identity and integer shifts reproduce the image exactly") {
  const int N = 2, H = 7, W = 9;
  for (int C : {1, 3, 5}) {
    auto img = to_float(uniform(size_t(N) * H * W * C, 30 + C, -1, 1));
    for (int shift : {0, 2, -3}) {
      std::vector<float> xy(N * H * W * 2);
      for (int n = 0; n < N; ++n)
        for (int v = 0; v < H; ++v)
          for (int u = 0; u < W; ++u) {
            xy[2 * ((n * H + v) * W + u)] = float(u + shift);
            xy[2 * ((n * H + v) * W + u) + 1] = float(v);
          }
      for (Padding pad : {Padding::Border, Padding::Zeros}) {
        SampleGeom g{N, H, W, C, H, W, pad};
        std::vector<float> out(g.out_numel()), valid(N * H * W);
        grid_sample(g, img.data(), xy.data(), out.data(), valid.data());
        for (int n = 0; n < N; ++n)
          for (int v = 0; v < H; ++v)
            for (int u = 0; u < W; ++u) {
              const int src = u + shift;
              const bool in = src >= 0 && src < W;
              const int cs = std::clamp(src, 0, W - 1);
              CHECK(valid[(n * H + v) * W + u] == (in ? 1.f : 0.f));
              for (int c = 0; c < C; ++c) {
                const float expect = (in || pad == Padding::Border) ? img[((n * H + v) * W + cs) * C + c] : 0.f;
                CHECK(out[((n * H + v) * W + u) * C + c] == expect);
              }
            }
      }
    }
  }
}

TEST_CASE("grid sample: fast versus reference (forward, both gradients), thread determinism") {
  for (const cases::GridSampleCase& cs : cases::grid_sample_cases(cases::kGridKernelTest)) {
    for (Padding pad : {Padding::Border, Padding::Zeros}) {
      SampleGeom g{cs.N, cs.H, cs.W, cs.C, cs.Ho, cs.Wo, pad};
      CAPTURE(cs.H);
      CAPTURE(cs.C);
      CAPTURE(int(pad));
      auto img = to_float(uniform(g.image_numel(), 40 + cs.C, -1, 1));
      auto xy = to_float(sample_coords(cs.N, cs.Ho, cs.Wo, cs.H, cs.W, 41 + cs.H, 2.0));
      auto go = to_float(uniform(g.out_numel(), 42, -1, 1));
      std::vector<float> a(g.out_numel()), b(g.out_numel()), va(cs.N * cs.Ho * cs.Wo), vb(va.size());
      grid_sample(g, img.data(), xy.data(), a.data(), va.data());
      grid_sample_ref(g, img.data(), xy.data(), b.data(), vb.data());
      CHECK(max_abs_diff(to_double(a), to_double(b)) == 0.0);
      CHECK(va == vb);

      std::vector<float> di(g.image_numel(), 0.5f), dc(g.coords_numel(), 0.5f), di_r(di), dc_r(dc);
      grid_sample_backward(g, img.data(), xy.data(), go.data(), di.data(), dc.data());
      grid_sample_backward_ref(g, img.data(), xy.data(), go.data(), di_r.data(), dc_r.data());
      CHECK(max_abs_diff(to_double(di), to_double(di_r)) <= 1e-5);
      CHECK(max_abs_diff(to_double(dc), to_double(dc_r)) == 0.0);

      std::vector<float> di1(g.image_numel(), 0.f), dc1(g.coords_numel(), 0.f), di2(di1), dc2(dc1);
      with_threads(1, [&] { grid_sample_backward(g, img.data(), xy.data(), go.data(), di1.data(), dc1.data()); });
      with_threads(2, [&] { grid_sample_backward(g, img.data(), xy.data(), go.data(), di2.data(), dc2.data()); });
      CHECK(di1 == di2);
      CHECK(dc1 == dc2);
    }
  }
}

TEST_CASE("grid sample: near-identity warps (span method of the image gradient) against the reference") {
  // Small smooth motion keeps each output row's source rows within a few rows, so the fast image
  // gradient takes its span path (the random coordinates above take the bucketed path).
  for (int C : {1, 3, 5})
    for (Padding pad : {Padding::Border, Padding::Zeros}) {
      SampleGeom g{2, 75, 37, C, 75, 37, pad};
      auto jit = uniform(g.coords_numel(), 60 + C, -0.4, 0.4);
      std::vector<float> xy(g.coords_numel());
      for (int n = 0; n < g.N; ++n)
        for (int v = 0; v < g.Ho; ++v)
          for (int u = 0; u < g.Wo; ++u) {
            const int64_t p = (int64_t(n) * g.Ho + v) * g.Wo + u;
            xy[2 * p] = float(u + 2.5 * std::sin(0.2 * v + n) + jit[2 * p]);
            xy[2 * p + 1] = float(v + 3.0 * std::cos(0.15 * u) - 1.0 + jit[2 * p + 1]);
          }
      auto img = to_float(uniform(g.image_numel(), 61, -1, 1));
      auto go = to_float(uniform(g.out_numel(), 62, -1, 1));
      std::vector<float> di(g.image_numel(), 0.f), di_r(di), di1(di);
      grid_sample_backward(g, img.data(), xy.data(), go.data(), di.data(), nullptr);
      grid_sample_backward_ref<float>(g, img.data(), xy.data(), go.data(), di_r.data(), nullptr);
      CHECK(max_abs_diff(to_double(di), to_double(di_r)) <= 1e-5);
      with_threads(1, [&] { grid_sample_backward(g, img.data(), xy.data(), go.data(), di1.data(), nullptr); });
      CHECK(di1 == di);
    }
}

TEST_CASE("grid sample: PyTorch boundary semantics of the coordinate gradient") {
  // 1×2×3×1 image; gradient of out w.r.t. x at x exactly 0, exactly W−1 and inside.
  std::vector<double> img = {1, 2, 4, 8, 16, 32};
  SampleGeom g{1, 2, 3, 1, 1, 4, Padding::Border};
  std::vector<double> xy = {0.0, 0.5, 2.0, 0.5, 0.5, 0.5, -0.7, 1.0}, out(4), dxy(8, 0.0), go(4, 1.0);
  grid_sample_ref(g, img.data(), xy.data(), out.data());
  CHECK(out[0] == doctest::Approx(4.5));   // (1+8)/2
  CHECK(out[1] == doctest::Approx(18.0));  // (4+32)/2
  CHECK(out[2] == doctest::Approx(6.75));  // ((1+2)/2 + (8+16)/2)/2
  CHECK(out[3] == 8.0);
  grid_sample_backward_ref<double>(g, img.data(), xy.data(), go.data(), nullptr, dxy.data());
  CHECK(dxy[0] == 0.0);  // x exactly 0: clamped, zero gradient (PyTorch's border rule)
  CHECK(dxy[1] == doctest::Approx(7.0));
  CHECK(dxy[2] == 0.0);  // x exactly W−1
  CHECK(dxy[4] == doctest::Approx((2 - 1) * 0.5 + (16 - 8) * 0.5));
  CHECK(dxy[6] == 0.0);  // clamped
  CHECK(dxy[7] == 0.0);  // y exactly H−1
  // Zeros padding at x = −1: only the ne corner (column 0) has a neighbour inside: d/dx = I(0,·).
  g.padding = Padding::Zeros;
  std::vector<double> xz = {-1.0, 0.0}, oz(1), dz(2, 0.0), gz(1, 1.0);
  g.Wo = 1;
  grid_sample_ref(g, img.data(), xz.data(), oz.data());
  CHECK(oz[0] == 0.0);
  grid_sample_backward_ref<double>(g, img.data(), xz.data(), gz.data(), nullptr, dz.data());
  CHECK(dz[0] == doctest::Approx(1.0));
}

TEST_CASE("grid sample: float64 gradient checks of the reference (image and coordinates)") {
  for (Padding pad : {Padding::Border, Padding::Zeros})
    for (const cases::GridSampleCase& cs : cases::grid_sample_cases(cases::kGridGradCheck)) {
      const int C = cs.C;
      SampleGeom g{cs.N, cs.H, cs.W, C, cs.Ho, cs.Wo, pad};
      auto img = uniform(g.image_numel(), 50 + C, -1, 1);
      auto xy = smooth_coords(g.N, g.Ho, g.Wo, g.H, g.W, 51 + C, 1.5);  // some clamped / outside
      auto r = uniform(g.out_numel(), 52, -1, 1);
      std::vector<double> di(img.size(), 0.0), dc(xy.size(), 0.0);
      grid_sample_backward_ref(g, img.data(), xy.data(), r.data(), di.data(), dc.data());
      check_gradient(
          [&](const std::vector<double>& x) {
            std::vector<double> y(r.size());
            grid_sample_ref(g, x.data(), xy.data(), y.data());
            return y;
          },
          img, r, di, pad == Padding::Border ? "grid_sample dimage border" : "grid_sample dimage zeros");
      check_gradient(
          [&](const std::vector<double>& x) {
            std::vector<double> y(r.size());
            grid_sample_ref(g, img.data(), x.data(), y.data());
            return y;
          },
          xy, r, dc, pad == Padding::Border ? "grid_sample dcoords border" : "grid_sample dcoords zeros");
    }
  SampleGeom bad{1, 0, 3, 1, 1, 1, Padding::Border};
  std::vector<float> dummy(8);
  CHECK_THROWS_AS(grid_sample(bad, dummy.data(), dummy.data(), dummy.data()), std::invalid_argument);
}
