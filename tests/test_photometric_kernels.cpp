// Photometric kernels: SSIM residual, colour L1, edge-aware smoothness, sparse-depth L1.
// Fast kernels against their references (random odd shapes, C = 1/3/5, heights crossing the band
// boundaries), exact hand-computed cases, thread determinism, and float64 gradient checks of the
// reference kernels against central differences of a random projection Σ r·f.
#include <doctest/doctest.h>
#include <omp.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <stdexcept>
#include <vector>

#include "engine/rng.h"
#include "kernels/photometric.h"
#include "kernels/ssim.h"
#include "tests/cases/photometric_cases.h"

using namespace mondi;
using namespace mondi::kernels;

namespace {

std::vector<double> uniform(size_t n, uint64_t seed, double lo, double hi) {
  Rng rng(seed, stream_id("photometric-test"));
  std::vector<double> v(n);
  for (size_t i = 0; i < n; ++i) v[i] = rng.uniform(i, lo, hi);
  return v;
}
std::vector<float> to_float(const std::vector<double>& v) { return std::vector<float>(v.begin(), v.end()); }
std::vector<double> to_double(const std::vector<float>& v) { return std::vector<double>(v.begin(), v.end()); }

double max_abs(const std::vector<double>& a) {
  double m = 0;
  for (double x : a) m = std::max(m, std::fabs(x));
  return m;
}
double max_abs_diff(const std::vector<double>& a, const std::vector<double>& b) {
  REQUIRE(a.size() == b.size());
  double m = 0;
  for (size_t i = 0; i < a.size(); ++i) m = std::max(m, std::fabs(a[i] - b[i]));
  return m;
}

// Central differences of `f` (a scalar function of the buffer `x`) at `count` spread-out elements
// against the analytic gradient `g`; returns the largest error relative to max|g|.
double numeric_gradient_error(std::vector<double>& x, const std::vector<double>& g,
                              const std::function<double()>& f, int count = 60, double h = 1e-6) {
  double scale = std::max(1e-12, max_abs(g)), worst = 0;
  const size_t step = std::max<size_t>(1, x.size() / size_t(count));
  for (size_t i = 0; i < x.size(); i += step) {
    const double orig = x[i];
    x[i] = orig + h;
    const double fp = f();
    x[i] = orig - h;
    const double fm = f();
    x[i] = orig;
    worst = std::max(worst, std::fabs((fp - fm) / (2 * h) - g[i]) / scale);
  }
  return worst;
}

template <class F> void with_threads(int n, F&& f) {
  const int prev = omp_get_max_threads();
  omp_set_num_threads(n);
  f();
  omp_set_num_threads(prev);
}

}  // namespace

// ------------------------------------------------------------------------------------------------ SSIM

TEST_CASE("ssim fast kernel matches the float64 reference (forward and backward, both scores)") {
  for (SsimScore mode : {SsimScore::ReferenceClampedSum, SsimScore::PaperOneMinusMean})
    for (const cases::ImageCase& d : cases::photometric_cases(cases::kSsimTest)) {
      CAPTURE(d.N); CAPTURE(d.H); CAPTURE(d.W); CAPTURE(d.C); const int mode_id = int(mode); CAPTURE(mode_id);
      const size_t E = size_t(d.N) * d.H * d.W * d.C, P = size_t(d.N) * d.H * d.W;
      auto x = uniform(E, 1, 0, 1), y = uniform(E, 2, 0, 1), g = uniform(P, 3, -1, 1);
      auto xf = to_float(x), yf = to_float(y), gf = to_float(g);
      std::vector<float> s(P);
      std::vector<double> sr(P);
      ssim_residual_forward(d.N, d.H, d.W, d.C, xf.data(), yf.data(), s.data(), mode);
      ssim_residual_forward_ref(d.N, d.H, d.W, d.C, x.data(), y.data(), sr.data(), mode);
      CHECK(max_abs_diff(to_double(s), sr) < 1e-5 * d.C);

      std::vector<float> dx(E, 0.5f), dy(E, -0.25f);  // backward adds into what is there
      std::vector<double> dxr(E, 0.0), dyr(E, 0.0);
      ssim_residual_backward(d.N, d.H, d.W, d.C, xf.data(), yf.data(), gf.data(), dx.data(), dy.data(), mode);
      ssim_residual_backward_ref(d.N, d.H, d.W, d.C, x.data(), y.data(), g.data(), dxr.data(), dyr.data(), mode);
      for (size_t i = 0; i < E; ++i) dxr[i] += 0.5, dyr[i] -= 0.25;
      CHECK(max_abs_diff(to_double(dx), dxr) < 1e-4 * std::max(1.0, max_abs(dxr)));
      CHECK(max_abs_diff(to_double(dy), dyr) < 1e-4 * std::max(1.0, max_abs(dyr)));
    }
}

TEST_CASE("ssim exact cases: identical images score 0, constant images give the closed form") {
  const int N = 1, H = 4, W = 5, C = 3;
  auto x = to_float(uniform(size_t(N) * H * W * C, 4, 0, 1));
  std::vector<float> s(size_t(N) * H * W, -1.0f);
  ssim_residual_forward(N, H, W, C, x.data(), x.data(), s.data());
  for (float v : s) CHECK(v == 0.0f);

  std::vector<double> a(size_t(N) * H * W * C, 0.5), b(a.size(), 0.25), sr(size_t(N) * H * W);
  std::vector<float> af = to_float(a), bf = to_float(b);
  const double ssim = (2 * 0.5 * 0.25 + 1e-4) / (0.25 + 0.0625 + 1e-4);
  ssim_residual_forward_ref(N, H, W, C, a.data(), b.data(), sr.data());
  ssim_residual_forward(N, H, W, C, af.data(), bf.data(), s.data());
  for (int p = 0; p < N * H * W; ++p) {
    CHECK(sr[p] == doctest::Approx(3 * (1 - ssim) / 2).epsilon(1e-12));
    CHECK(s[p] == doctest::Approx(3 * (1 - ssim) / 2).epsilon(1e-5));
  }
  ssim_residual_forward_ref(N, H, W, C, a.data(), b.data(), sr.data(), SsimScore::PaperOneMinusMean);
  for (int p = 0; p < N * H * W; ++p) CHECK(sr[p] == doctest::Approx(1 - ssim).epsilon(1e-12));
}

TEST_CASE("ssim reflection padding mirrors without repeating the edge") {
  // 1 channel, 2x3 image; output (0,0) sees rows {1,0,1} and columns {1,0,1}.
  const double x[6] = {0.1, 0.7, 0.3, 0.9, 0.2, 0.6}, y[6] = {0.4, 0.4, 0.8, 0.1, 0.5, 0.3};
  double mx = 0, my = 0, xx = 0, yy = 0, xy = 0;
  for (int v : {1, 0, 1})
    for (int u : {1, 0, 1}) {
      double a = x[v * 3 + u], b = y[v * 3 + u];
      mx += a / 9, my += b / 9, xx += a * a / 9, yy += b * b / 9, xy += a * b / 9;
    }
  const double ssim = ((2 * mx * my + 1e-4) * (2 * (xy - mx * my) + 9e-4)) /
                      ((mx * mx + my * my + 1e-4) * ((xx - mx * mx) + (yy - my * my) + 9e-4));
  double s[6];
  ssim_residual_forward_ref(1, 2, 3, 1, x, y, s);
  CHECK(s[0] == doctest::Approx(std::clamp((1 - ssim) / 2, 0.0, 1.0)).epsilon(1e-12));
  float xf[6], yf[6], sf[6];
  for (int i = 0; i < 6; ++i) xf[i] = float(x[i]), yf[i] = float(y[i]);
  ssim_residual_forward(1, 2, 3, 1, xf, yf, sf);
  for (int i = 0; i < 6; ++i) CHECK(sf[i] == doctest::Approx(s[i]).epsilon(1e-4));
}

TEST_CASE("ssim fast kernels are bitwise identical for 1 and 2 threads") {
  for (const cases::ImageCase& d : cases::photometric_cases(cases::kSsimThreads)) {
  const int N = d.N, H = d.H, W = d.W, C = d.C;
  const size_t E = size_t(N) * H * W * C, P = size_t(N) * H * W;
  auto x = to_float(uniform(E, 5, 0, 1)), y = to_float(uniform(E, 6, 0, 1)), g = to_float(uniform(P, 7, -1, 1));
  std::vector<float> s1(P), s2(P), dx1(E, 0), dy1(E, 0), dx2(E, 0), dy2(E, 0);
  with_threads(1, [&] {
    ssim_residual_forward(N, H, W, C, x.data(), y.data(), s1.data());
    ssim_residual_backward(N, H, W, C, x.data(), y.data(), g.data(), dx1.data(), dy1.data());
  });
  with_threads(2, [&] {
    ssim_residual_forward(N, H, W, C, x.data(), y.data(), s2.data());
    ssim_residual_backward(N, H, W, C, x.data(), y.data(), g.data(), dx2.data(), dy2.data());
  });
  CHECK(s1 == s2);
  CHECK(dx1 == dx2);
  CHECK(dy1 == dy2);
  }
}

TEST_CASE("ssim float64 reference gradient matches central differences (both images, both scores)") {
  for (SsimScore mode : {SsimScore::ReferenceClampedSum, SsimScore::PaperOneMinusMean})
    for (const cases::ImageCase& d : cases::photometric_cases(cases::kGradCheck)) {
      CAPTURE(d.H); CAPTURE(d.W); const int mode_id = int(mode); CAPTURE(mode_id);
      const size_t E = size_t(d.N) * d.H * d.W * d.C, P = size_t(d.N) * d.H * d.W;
      auto x = uniform(E, 8, 0, 1), y = uniform(E, 9, 0, 1), r = uniform(P, 10, -1, 1);
      std::vector<double> gx(E, 0), gy(E, 0), s(P);
      ssim_residual_backward_ref(d.N, d.H, d.W, d.C, x.data(), y.data(), r.data(), gx.data(), gy.data(), mode);
      auto f = [&] {
        ssim_residual_forward_ref(d.N, d.H, d.W, d.C, x.data(), y.data(), s.data(), mode);
        double acc = 0;
        for (size_t p = 0; p < P; ++p) acc += r[p] * s[p];
        return acc;
      };
      CHECK(numeric_gradient_error(x, gx, f, 200) < 1e-6);
      CHECK(numeric_gradient_error(y, gy, f, 200) < 1e-6);
    }
}

TEST_CASE("ssim gradient vanishes for identical images (SSIM is maximal, score at the clamp bound 0)") {
  const int H = 3, W = 3, C = 1;
  std::vector<double> x = uniform(9, 11, 0, 1), gx(9, 0), gy(9, 0), ds(9, 1.0);
  ssim_residual_backward_ref(1, H, W, C, x.data(), x.data(), ds.data(), gx.data(), gy.data());
  CHECK(max_abs(gx) < 1e-9);
  CHECK(max_abs(gy) < 1e-9);
}

TEST_CASE("ssim rejects images too small for reflection padding") {
  float a[3] = {0, 0, 0}, s[3];
  CHECK_THROWS_AS(ssim_residual_forward(1, 1, 3, 1, a, a, s), std::invalid_argument);
  CHECK_THROWS_AS(ssim_residual_forward_ref(1, 3, 1, 1, a, a, s), std::invalid_argument);
}

// ------------------------------------------------------------------------------------------------ colour L1

TEST_CASE("colour L1: fast matches reference, exact integers, sign(0) = 0, gradient check") {
  for (const cases::ImageCase& s : cases::photometric_cases(cases::kLossTest)) {
    const int C = s.C;
    const int64_t P = int64_t(s.N) * s.H * s.W;
    auto a = uniform(size_t(P) * C, 12, 0, 1), b = uniform(size_t(P) * C, 13, 0, 1), g = uniform(size_t(P), 14, -1, 1);
    auto af = to_float(a), bf = to_float(b), gf = to_float(g);
    std::vector<float> c(P), da(P * C, 0), db(P * C, 0);
    std::vector<double> cr(P), dar(P * C, 0), dbr(P * C, 0);
    color_l1_forward(P, C, af.data(), bf.data(), c.data());
    color_l1_forward_ref(P, C, a.data(), b.data(), cr.data());
    CHECK(max_abs_diff(to_double(c), cr) < 1e-6);
    color_l1_backward(P, C, af.data(), bf.data(), gf.data(), da.data(), db.data());
    color_l1_backward_ref(P, C, a.data(), b.data(), g.data(), dar.data(), dbr.data());
    CHECK(max_abs_diff(to_double(da), dar) < 1e-6);
    CHECK(max_abs_diff(to_double(db), dbr) < 1e-6);
    auto f = [&] {
      color_l1_forward_ref(P, C, a.data(), b.data(), cr.data());
      double s = 0;
      for (int64_t p = 0; p < P; ++p) s += g[p] * cr[p];
      return s;
    };
    CHECK(numeric_gradient_error(a, dar, f) < 1e-6);
    CHECK(numeric_gradient_error(b, dbr, f) < 1e-6);
  }
  const float a[6] = {3, 1, 4, 1, 5, 9}, b[6] = {2, 7, 4, 1, 8, 2};
  float c[2], dc[2] = {1, 2}, da[6] = {0}, db[6] = {0};
  color_l1_forward(2, 3, a, b, c);
  CHECK(c[0] == 7.0f);
  CHECK(c[1] == 10.0f);
  color_l1_backward(2, 3, a, b, dc, da, db);
  const float want[6] = {1, -1, 0, 0, -2, 2};
  for (int i = 0; i < 6; ++i) {
    CHECK(da[i] == want[i]);
    CHECK(db[i] == -want[i]);
  }
}

// ------------------------------------------------------------------------------------------------ smoothness

TEST_CASE("smoothness: hand-computed case") {
  // d = [[0, 1], [3, 3]], constant image (λ = 1): x-term mean(|0−1|, |3−3|) = 0.5, y-term mean(3, 2) = 2.5.
  const float d[4] = {0, 1, 3, 3}, img[4 * 3] = {0};
  CHECK(smoothness_forward(1, 2, 2, 3, d, img, nullptr) == doctest::Approx(3.0).epsilon(1e-12));
  const float w[4] = {0.5f, 1, 0.25f, 1};  // weights at the left / upper pixel of each difference
  CHECK(smoothness_forward(1, 2, 2, 3, d, img, w) == doctest::Approx(0.5 * (0.5 + 0) + 0.5 * (0.5 * 3 + 1 * 2)).epsilon(1e-12));
  // An image edge of height 0.6 in one channel of 3 gives λ = exp(−0.2).
  float img2[4 * 3] = {0};
  img2[3 * 1 + 0] = 0.6f;  // pixel (0,1)
  img2[3 * 3 + 0] = 0.6f;  // pixel (1,1)
  const double lam = std::exp(-0.6 / 3);
  CHECK(smoothness_forward(1, 2, 2, 3, d, img2, nullptr) ==
        doctest::Approx((lam * 1 + lam * 0) / 2 + (3 + 2) / 2.0).epsilon(1e-6));
  float dd[4] = {0, 0, 0, 0};
  smoothness_backward(1, 2, 2, 3, d, img, nullptr, 1.0, dd);
  // x-term: t(0,0) = 0.5·sgn(−1) = −0.5 → dd(0,0) −0.5, dd(0,1) +0.5; row 1 has ∂x = 0.
  // y-term: t(0,0) = 0.5·sgn(−3), t(0,1) = 0.5·sgn(−2) → dd(0,·) −0.5, dd(1,·) +0.5.
  CHECK(dd[0] == -1.0f);
  CHECK(dd[1] == 0.0f);
  CHECK(dd[2] == 0.5f);
  CHECK(dd[3] == 0.5f);
  // Degenerate grids: a single column has no x-term, a single row no y-term.
  const float col[3] = {1, 2, 4}, imgc[3] = {0, 0, 0};
  CHECK(smoothness_forward(1, 3, 1, 1, col, imgc, nullptr) == doctest::Approx(1.5));
}

TEST_CASE("smoothness: fast matches reference, thread determinism, float64 gradient check") {
  for (const cases::ImageCase& s : cases::photometric_cases(cases::kLossTest))
    for (bool weighted : {false, true}) {
      CAPTURE(s.H); CAPTURE(s.W); CAPTURE(weighted);
      const size_t P = size_t(s.N) * s.H * s.W;
      auto d = uniform(P, 15, 0.1, 5), img = uniform(P * s.C, 16, 0, 1), w = uniform(P, 17, 0.2, 1);
      auto df = to_float(d), imgf = to_float(img), wf = to_float(w);
      const double* wr = weighted ? w.data() : nullptr;
      const float* wq = weighted ? wf.data() : nullptr;
      const double lf = smoothness_forward(s.N, s.H, s.W, s.C, df.data(), imgf.data(), wq);
      const double lr = smoothness_forward_ref(s.N, s.H, s.W, s.C, d.data(), img.data(), wr);
      CHECK(lf == doctest::Approx(lr).epsilon(1e-5));
      std::vector<float> g1(P, 0), g2(P, 0);
      with_threads(1, [&] { smoothness_backward(s.N, s.H, s.W, s.C, df.data(), imgf.data(), wq, 0.7, g1.data()); });
      with_threads(2, [&] { smoothness_backward(s.N, s.H, s.W, s.C, df.data(), imgf.data(), wq, 0.7, g2.data()); });
      CHECK(g1 == g2);
      double l1 = 0, l2 = 0;
      with_threads(1, [&] { l1 = smoothness_forward(s.N, s.H, s.W, s.C, df.data(), imgf.data(), wq); });
      with_threads(2, [&] { l2 = smoothness_forward(s.N, s.H, s.W, s.C, df.data(), imgf.data(), wq); });
      CHECK(l1 == l2);
      std::vector<double> gr(P, 0);
      smoothness_backward_ref(s.N, s.H, s.W, s.C, d.data(), img.data(), wr, 0.7, gr.data());
      CHECK(max_abs_diff(to_double(g1), gr) < 1e-5 * max_abs(gr));
      auto f = [&] { return 0.7 * smoothness_forward_ref(s.N, s.H, s.W, s.C, d.data(), img.data(), wr); };
      CHECK(numeric_gradient_error(d, gr, f, 100) < 1e-6);
    }
}

// ------------------------------------------------------------------------------------------------ sparse L1

TEST_CASE("sparse L1: hand-computed case, empty validity contributes 0") {
  // Image 0: v = [1, 0, 1], |d − z| = [1, 5, 3] → 4 / 2 = 2. Image 1: no valid point → 0. Mean = 1.
  const float d[6] = {2, 5, 0, 1, 1, 1}, z[6] = {1, 0, 3, 0, 0, 0}, v[6] = {1, 0, 1, 0, 0, 0};
  CHECK(sparse_l1_forward(2, 3, d, z, v) == 1.0);
  CHECK(sparse_l1_forward_ref<float>(2, 3, d, z, v) == 1.0f);
  float dd[6] = {0};
  sparse_l1_backward(2, 3, d, z, v, 1.0, dd);
  const float want[6] = {0.25f, 0, -0.25f, 0, 0, 0};
  for (int i = 0; i < 6; ++i) CHECK(dd[i] == want[i]);
}

TEST_CASE("sparse L1: fast matches reference, thread determinism, float64 gradient check") {
  for (const cases::ImageCase& s : cases::photometric_cases(cases::kLossTest)) {
  const int N = s.N;
  const int64_t HW = int64_t(s.H) * s.W;
  auto d = uniform(N * HW, 18, 0.1, 5), z = uniform(N * HW, 19, 0.1, 5), u = uniform(N * HW, 20, 0, 1);
  std::vector<double> v(N * HW);
  for (size_t i = 0; i < v.size(); ++i) v[i] = u[i] < 0.3 ? 1.0 : 0.0;
  auto df = to_float(d), zf = to_float(z), vf = to_float(v);
  double l1 = 0, l2 = 0;
  std::vector<float> g1(N * HW, 0), g2(N * HW, 0);
  with_threads(1, [&] {
    l1 = sparse_l1_forward(N, HW, df.data(), zf.data(), vf.data());
    sparse_l1_backward(N, HW, df.data(), zf.data(), vf.data(), 2.0, g1.data());
  });
  with_threads(2, [&] {
    l2 = sparse_l1_forward(N, HW, df.data(), zf.data(), vf.data());
    sparse_l1_backward(N, HW, df.data(), zf.data(), vf.data(), 2.0, g2.data());
  });
  CHECK(l1 == l2);
  CHECK(g1 == g2);
  CHECK(l1 == doctest::Approx(sparse_l1_forward_ref(N, HW, d.data(), z.data(), v.data())).epsilon(1e-6));
  std::vector<double> gr(N * HW, 0);
  sparse_l1_backward_ref(N, HW, d.data(), z.data(), v.data(), 2.0, gr.data());
  CHECK(max_abs_diff(to_double(g1), gr) < 1e-6);
  auto f = [&] { return 2.0 * sparse_l1_forward_ref(N, HW, d.data(), z.data(), v.data()); };
  CHECK(numeric_gradient_error(d, gr, f, int(std::min<int64_t>(N * HW, 200))) < 1e-6);
  }
}
