// Large-window stride-1 pooling (max and min-over-non-zero, docs/reference-behaviour.md §S2D) and the 3×3 min-dilation
// (§Ensemble step 3): the van Herk/Gil-Werman fast kernel against the direct reference (values AND
// source indices equal exactly) on random shapes with many ties, windows 1..29 including windows
// larger than the image, hand-made tie cases for the row-major-first rule, backward routing,
// thread determinism, and a float64 gradient check of the reference on tie-free data.
#include <doctest/doctest.h>
#include <omp.h>

#include <cmath>
#include <stdexcept>
#include <vector>

#include "engine/rng.h"
#include "kernels/pool.h"
#include "tests/cases/pool_cases.h"

using namespace mondi;
using namespace mondi::kernels;

namespace {

// Sparse map of small integers: zero with probability `p_zero`, else 1..levels (lots of ties).
std::vector<float> sparse_ints(size_t n, uint64_t seed, double p_zero, int levels) {
  Rng rng(seed, stream_id("pool-test"));
  std::vector<float> v(n);
  for (size_t i = 0; i < n; ++i)
    v[i] = rng.uniform(2 * i) < p_zero ? 0.0f : float(1 + rng.below(2 * i + 1, uint64_t(levels)));
  return v;
}

template <class F> void with_threads(int n, F&& f) {
  const int prev = omp_get_max_threads();
  omp_set_num_threads(n);
  f();
  omp_set_num_threads(prev);
}

struct Dims {
  int N, H, W, C;
};

std::vector<Dims> shapes_for(cases::PoolUse use) {
  std::vector<Dims> v;
  for (const cases::PoolCase& c : cases::pool_cases(use)) v.push_back({c.N, c.H, c.W, c.C});
  return v;
}

void check_against_reference(PoolKind kind, const Dims& d, int s, const std::vector<float>& x) {
  const size_t E = size_t(d.N) * d.H * d.W * d.C;
  std::vector<float> y(E, -7), yr(E, -7);
  std::vector<int32_t> a(E, -9), ar(E, -9);
  pool2d_forward(kind, d.N, d.H, d.W, d.C, s, x.data(), y.data(), a.data());
  pool2d_forward_ref(kind, d.N, d.H, d.W, d.C, s, x.data(), yr.data(), ar.data());
  CHECK(y == yr);
  CHECK(a == ar);
  // Backward with small-integer gradients: sums are exact, so fast and reference agree bitwise.
  std::vector<float> dy = sparse_ints(E, 99, 0.0, 5), dx(E, 1), dxr(E, 1);
  pool2d_backward(d.N, d.H, d.W, d.C, s, a.data(), dy.data(), dx.data());
  pool2d_backward_ref(d.N, d.H, d.W, d.C, ar.data(), dy.data(), dxr.data());
  CHECK(dx == dxr);
}

}  // namespace

TEST_CASE("pool fast kernel equals the reference exactly (values, indices, backward) on tie-heavy data") {
  for (const Dims& d : shapes_for(cases::kPoolTest))
    for (int s : cases::kPoolWindows)
      for (PoolKind kind : {PoolKind::Max, PoolKind::MinNonZero})
        for (double p_zero : {0.0, 0.5, 0.97}) {
          CAPTURE(d.N); CAPTURE(d.H); CAPTURE(d.W); CAPTURE(d.C); CAPTURE(s); const int kind_id = int(kind); CAPTURE(kind_id); CAPTURE(p_zero);
          auto x = sparse_ints(size_t(d.N) * d.H * d.W * d.C, uint64_t(s * 131 + d.H), p_zero, 4);
          check_against_reference(kind, d, s, x);
        }
}

TEST_CASE("pool on real-valued sparse depth (distinct values), including negative and large depths") {
  for (const Dims& d : shapes_for(cases::kPoolDepth)) {
  const size_t E = size_t(d.N) * d.H * d.W;
  Rng rng(3, stream_id("pool-depth"));
  std::vector<float> x(E);
  for (size_t i = 0; i < E; ++i) x[i] = rng.uniform(2 * i) < 0.9 ? 0.0f : float(rng.uniform(2 * i + 1, 0.1, 8.0));
  x[5] = -2.0f;    // negative values are ordinary values for both pools
  x[77] = 1500.f;  // beyond the reference's 999 sentinel: still the true minimum/maximum here
  for (int s : cases::kPoolWindows)
    for (PoolKind kind : {PoolKind::Max, PoolKind::MinNonZero}) check_against_reference(kind, d, s, x);
  }
}

TEST_CASE("ties go to the first candidate in row-major order of the window") {
  // 3x3 of equal values: every output takes the top-left pixel of its clipped window.
  std::vector<float> x(9, 5.0f), y(9);
  std::vector<int32_t> a(9);
  pool2d_forward(PoolKind::Max, 1, 3, 3, 1, 3, x.data(), y.data(), a.data());
  const int32_t want[9] = {0, 0, 1, 0, 0, 1, 3, 3, 4};
  for (int i = 0; i < 9; ++i) CHECK(a[i] == want[i]);
  // Maxima at (0,2) and (1,0): row-major first is (0,2) = 2, although (1,0) comes first column-major.
  std::vector<float> z = {0, 0, 7, 7, 0, 0, 0, 0, 0};
  pool2d_forward(PoolKind::Max, 1, 3, 3, 1, 3, z.data(), y.data(), a.data());
  CHECK(y[4] == 7.0f);
  CHECK(a[4] == 2);
  // Same for the min over non-zero values, with zeros ignored.
  std::vector<float> m = {0, 9, 2, 2, 0, 3, 0, 0, 0};
  pool2d_forward(PoolKind::MinNonZero, 1, 3, 3, 1, 3, m.data(), y.data(), a.data());
  CHECK(y[4] == 2.0f);
  CHECK(a[4] == 2);
  CHECK(y[6] == 2.0f);  // window of (2,0): rows 1-2, cols 0-1 -> only 2 at (1,0)
  CHECK(a[6] == 3);
  CHECK(y[8] == 3.0f);  // window of (2,2): rows 1-2, cols 1-2 -> 3 at (1,2)
  CHECK(a[8] == 5);
}

TEST_CASE("min over non-zero: empty windows give 0 and no gradient; 3x3 min-dilation") {
  // 1x5 row: [0 0 0 0 4]; window 3.
  std::vector<float> x = {0, 0, 0, 0, 4}, y(5);
  std::vector<int32_t> a(5);
  pool2d_forward(PoolKind::MinNonZero, 1, 1, 5, 1, 3, x.data(), y.data(), a.data());
  const float wy[5] = {0, 0, 0, 4, 4};
  const int32_t wa[5] = {-1, -1, -1, 4, 4};
  for (int i = 0; i < 5; ++i) {
    CHECK(y[i] == wy[i]);
    CHECK(a[i] == wa[i]);
  }
  std::vector<float> dy(5, 1.0f), dx(5, 0.0f);
  pool2d_backward(1, 1, 5, 1, 3, a.data(), dy.data(), dx.data());
  const float wdx[5] = {0, 0, 0, 0, 2};
  for (int i = 0; i < 5; ++i) CHECK(dx[i] == wdx[i]);
  // Max pool of the same row: zeros participate (first zero wins the all-zero windows).
  pool2d_forward(PoolKind::Max, 1, 1, 5, 1, 3, x.data(), y.data(), a.data());
  const int32_t wam[5] = {0, 0, 1, 4, 4};
  for (int i = 0; i < 5; ++i) CHECK(a[i] == wam[i]);

  // Min-dilation on a 4x4 sparse map.
  const std::vector<float> z = {0, 0, 0, 0,  //
                                0, 2, 0, 0,  //
                                0, 0, 0, 5,  //
                                1, 0, 0, 0};
  std::vector<float> zt(16);
  sparse_min_dilate3(1, 4, 4, z.data(), zt.data());
  const std::vector<float> want = {2, 2, 2, 0,  //
                                   2, 2, 2, 5,  //
                                   1, 1, 2, 5,  //
                                   1, 1, 5, 5};
  CHECK(zt == want);
}

TEST_CASE("pool kernels are bitwise identical for 1 and 2 threads") {
  for (const Dims& d : shapes_for(cases::kPoolThreads)) {
  const size_t E = size_t(d.N) * d.H * d.W * d.C;
  Rng rng(4, stream_id("pool-threads"));
  std::vector<float> x(E), dy(E);
  for (size_t i = 0; i < E; ++i) x[i] = rng.uniform(2 * i) < 0.8 ? 0.0f : float(rng.uniform(2 * i + 1));
  for (size_t i = 0; i < E; ++i) dy[i] = float(rng.normal(i + 3 * E));
  for (PoolKind kind : {PoolKind::Max, PoolKind::MinNonZero})
    for (int s : cases::kPoolWindows) {
      std::vector<float> y1(E), y2(E), dx1(E, 0), dx2(E, 0);
      std::vector<int32_t> a1(E), a2(E);
      with_threads(1, [&] {
        pool2d_forward(kind, d.N, d.H, d.W, d.C, s, x.data(), y1.data(), a1.data());
        pool2d_backward(d.N, d.H, d.W, d.C, s, a1.data(), dy.data(), dx1.data());
      });
      with_threads(2, [&] {
        pool2d_forward(kind, d.N, d.H, d.W, d.C, s, x.data(), y2.data(), a2.data());
        pool2d_backward(d.N, d.H, d.W, d.C, s, a2.data(), dy.data(), dx2.data());
      });
      CHECK(y1 == y2);
      CHECK(a1 == a2);
      CHECK(dx1 == dx2);
    }
  }
}

TEST_CASE("pool float64 reference gradient matches central differences on tie-free data") {
  for (const Dims& d : shapes_for(cases::kPoolGradCheck)) {
  const size_t E = size_t(d.N) * d.H * d.W * d.C;
  Rng rng(5, stream_id("pool-grad"));
  // Distinct values well apart (a shuffled grid with spacing 0.01) so ±h never changes a winner.
  std::vector<double> x(E), r(E);
  for (size_t i = 0; i < E; ++i) x[i] = 0.5 + 0.01 * double((i * 37) % E), r[i] = rng.uniform(i, -1, 1);
  for (int s : cases::kPoolGradCheckWindows)
    for (PoolKind kind : {PoolKind::Max, PoolKind::MinNonZero}) {
      std::vector<double> y(E), g(E, 0.0);
      std::vector<int32_t> a(E);
      pool2d_forward_ref(kind, d.N, d.H, d.W, d.C, s, x.data(), y.data(), a.data());
      pool2d_backward_ref(d.N, d.H, d.W, d.C, a.data(), r.data(), g.data());
      const double h = 1e-6;
      double worst = 0;
      for (size_t i = 0; i < E; ++i) {
        const double o = x[i];
        double f[2];
        for (int k = 0; k < 2; ++k) {
          x[i] = o + (k ? -h : h);
          pool2d_forward_ref(kind, d.N, d.H, d.W, d.C, s, x.data(), y.data(), a.data());
          f[k] = 0;
          for (size_t j = 0; j < E; ++j) f[k] += r[j] * y[j];
        }
        x[i] = o;
        worst = std::max(worst, std::fabs((f[0] - f[1]) / (2 * h) - g[i]));
      }
      CHECK(worst < 1e-7);
    }
  }
}

TEST_CASE("pool rejects even windows and bad shapes") {
  float a[4] = {0, 0, 0, 0}, b[4];
  CHECK_THROWS_AS(pool2d_forward(PoolKind::Max, 1, 2, 2, 1, 4, a, b, nullptr), std::invalid_argument);
  CHECK_THROWS_AS(pool2d_forward(PoolKind::Max, 1, 0, 2, 1, 3, a, b, nullptr), std::invalid_argument);
}
