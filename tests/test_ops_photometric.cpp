// Photometric and pooling autograd ops: float64 gradient checks through the tape (central differences,
// random projection, accumulation into existing gradients), float32 (fast kernels) against float64
// (reference kernels) through the same ops, and shape/dtype errors.
#include <doctest/doctest.h>

#include <cmath>
#include <stdexcept>

#include "engine/gradcheck.h"
#include "engine/ops_photometric.h"
#include "engine/ops_pool.h"
#include "tests/cases/photometric_cases.h"
#include "tests/cases/pool_cases.h"

using namespace mondi;

namespace {
void expect_ok(const GradcheckResult& r, const char* what, double tol = 1e-6) {
  INFO(what << ": max rel err " << r.max_rel_err << " (" << r.worst << ")");
  CHECK(r.accumulates);
  CHECK(r.max_rel_err <= tol);
}

double max_abs_diff(const Tensor& a, const Tensor& b) {
  auto x = a.to_vector(), y = b.to_vector();
  REQUIRE(x.size() == y.size());
  double m = 0;
  for (size_t i = 0; i < x.size(); ++i) m = std::max(m, std::fabs(x[i] - y[i]));
  return m;
}

// Distinct values 0.01 apart (a permutation of a grid), optionally with every k-th one zeroed.
Tensor separated(const Shape& shape, int zero_every = 0) {
  Tensor t = Tensor::empty(shape, DType::F64);
  const int64_t n = t.numel();
  for (int64_t i = 0; i < n; ++i) {
    double v = 0.5 + 0.01 * double((i * 61) % n);
    if (zero_every && i % zero_every == 0) v = 0;
    t.data<double>()[i] = v;
  }
  return t;
}
}  // namespace

TEST_CASE("gradcheck: ssim residual w.r.t. both images (both scores), colour L1") {
  for (const cases::ImageCase& d : cases::photometric_cases(cases::kGradCheck)) {
    INFO(d.N << "x" << d.H << "x" << d.W << "x" << d.C);
    Tensor a = random_tensor({d.N, d.H, d.W, d.C}, 1, 0, 1), b = random_tensor({d.N, d.H, d.W, d.C}, 2, 0, 1);
    expect_ok(gradcheck([](auto& v) { return ssim_residual(v[0], v[1]); }, {a, b}), "ssim clamped sum");
    expect_ok(gradcheck([](auto& v) { return ssim_residual(v[0], v[1], kernels::SsimScore::PaperOneMinusMean); },
                        {a, b}),
              "ssim 1-SSIM");
    expect_ok(gradcheck([](auto& v) { return color_l1(v[0], v[1]); }, {a, b}), "color l1");
  }
}

TEST_CASE("gradcheck: smoothness (with and without weight map) and sparse L1") {
  Tensor d = random_tensor({2, 6, 7, 1}, 5, 0.5, 4.0);
  Tensor img = random_tensor({2, 6, 7, 3}, 6, 0, 1), w = random_tensor({2, 6, 7, 1}, 7, 0.2, 1.0);
  expect_ok(gradcheck([img](auto& v) { return smoothness_loss(v[0], img); }, {d}), "smoothness");
  expect_ok(gradcheck([img, w](auto& v) { return smoothness_loss(v[0], img, w); }, {d}), "smoothness weighted");
  Tensor z = random_tensor({2, 6, 7, 1}, 8, 0.5, 4.0), u = random_tensor({2, 6, 7, 1}, 9, 0, 1);
  Tensor valid = Tensor::zeros({2, 6, 7, 1}, DType::F64);
  for (int64_t i = 0; i < valid.numel(); ++i) valid.data<double>()[i] = u.data<double>()[i] < 0.4 ? 1 : 0;
  expect_ok(gradcheck([z, valid](auto& v) { return sparse_l1_loss(v[0], z, valid); }, {d}), "sparse l1");
}

TEST_CASE("gradcheck: stride-1 max pool and min-over-non-zero pool (tie-free inputs)") {
  // (Zeros of a sparse input are not differentiable points of the min pool: ±h makes them candidates.)
  for (const cases::PoolCase& c : cases::pool_cases(cases::kPoolGradCheck)) {
    Tensor x = separated({c.N, c.H, c.W, c.C});
    for (int s : cases::kPoolGradCheckWindows) {
      INFO(c.N << "x" << c.H << "x" << c.W << "x" << c.C << " window " << s);
      expect_ok(gradcheck([s](auto& v) { return max_pool_stride1(v[0], s); }, {x}), "max pool");
      expect_ok(gradcheck([s](auto& v) { return min_nonzero_pool(v[0], s); }, {x}), "min pool");
    }
  }
}

TEST_CASE("float32 ops (fast kernels) agree with float64 ops (reference kernels)") {
  Tensor a = random_tensor({2, 37, 29, 3}, 10, 0, 1), b = random_tensor({2, 37, 29, 3}, 11, 0, 1);
  Tensor r = random_tensor({2, 37, 29, 1}, 12, -1, 1);
  Var a64(a, true), b64(b, true), a32(a.to(DType::F32), true), b32(b.to(DType::F32), true);
  // One forward + backward at a time: backward() consumes the whole tape.
  Var s64 = ssim_residual(a64, b64);
  backward(s64, r);
  Var s32 = ssim_residual(a32, b32);
  backward(s32, r.to(DType::F32));
  CHECK(max_abs_diff(s64.value(), s32.value()) < 3e-5);
  CHECK(max_abs_diff(a64.grad(), a32.grad()) < 1e-4);
  CHECK(max_abs_diff(b64.grad(), b32.grad()) < 1e-4);

  Tensor z = separated({2, 37, 29, 1}, 4);
  Var z64(z, true), z32(z.to(DType::F32), true);
  Var p64 = min_nonzero_pool(z64, 15);
  backward(p64, r);
  Var p32 = min_nonzero_pool(z32, 15);
  backward(p32, r.to(DType::F32));
  CHECK(max_abs_diff(p64.value(), p32.value()) < 1e-6);
  CHECK(max_abs_diff(z64.grad(), z32.grad()) < 1e-5);

  Tensor d = random_tensor({2, 37, 29, 1}, 13, 0.5, 4.0);
  Var d64(d, true), d32(d.to(DType::F32), true);
  Var l64 = smoothness_loss(d64, a.to(DType::F64));
  backward(l64);
  Var l32 = smoothness_loss(d32, a.to(DType::F32));
  backward(l32);
  CHECK(l32.value().at({0}) == doctest::Approx(l64.value().at({0})).epsilon(1e-5));
  CHECK(max_abs_diff(d64.grad(), d32.grad()) < 1e-7);
}

TEST_CASE("photometric and pooling ops name the bad argument") {
  Var a(Tensor::zeros({1, 4, 4, 3})), b(Tensor::zeros({1, 4, 5, 3}));
  CHECK_THROWS_AS(ssim_residual(a, b), std::invalid_argument);
  CHECK_THROWS_AS(color_l1(a, Var(Tensor::zeros({1, 4, 4, 3}, DType::F64))), std::invalid_argument);
  CHECK_THROWS_WITH_AS(smoothness_loss(a, Tensor::zeros({1, 4, 4, 3})), doctest::Contains("1 channel"),
                       std::invalid_argument);
  Var d(Tensor::zeros({1, 4, 4, 1}));
  CHECK_THROWS_WITH_AS(sparse_l1_loss(d, Tensor::zeros({1, 4, 4, 1}), Tensor::zeros({1, 4, 5, 1})),
                       doctest::Contains("validity"), std::invalid_argument);
  CHECK_THROWS_WITH_AS(max_pool_stride1(d, 4), doctest::Contains("odd"), std::invalid_argument);
}
