#include <doctest/doctest.h>

#include <cmath>
#include <limits>

#include "engine/colormap.h"
#include "train/data/corner_points.h"
#include "train/eval/metrics.h"
#include "train/eval/simulate_sparse.h"

using namespace mondi;
using namespace mondi::eval;

TEST_CASE("metrics on a hand-computed example (exact values)") {
  // Counted pixels (KITTI range): g = 1, 2, 4 with d̂ = 1.25, 2.5, 5; g = 0 is not counted.
  Tensor gt = Tensor::from({2, 2}, std::vector<float>{1.f, 2.f, 0.f, 4.f});
  Tensor pred = Tensor::from({2, 2}, std::vector<float>{1.25f, 2.5f, 7.f, 5.f});
  DepthMetrics m = evaluate_depth(pred, gt, kKittiRange);
  CHECK(m.n_pixels == 3);
  CHECK(m.n_nonpositive == 0);
  // mm errors 250, 500, 1000; inverse errors 1000 − 800 = 200, 500 − 400 = 100, 250 − 200 = 50 (1/km).
  CHECK(m.mae == doctest::Approx(1750.0 / 3).epsilon(1e-12));
  CHECK(m.rmse == doctest::Approx(std::sqrt(437500.0)).epsilon(1e-12));
  CHECK(m.imae == doctest::Approx(350.0 / 3).epsilon(1e-12));
  CHECK(m.irmse == doctest::Approx(std::sqrt(17500.0)).epsilon(1e-12));
  // float64 inputs give the same numbers.
  DepthMetrics m64 = evaluate_depth(pred.to(DType::F64), gt.to(DType::F64), kKittiRange);
  CHECK(m64.mae == m.mae);
}

TEST_CASE("evaluation range bounds are strict (VOID 0.2..5.0 m) and custom ranges parse") {
  Tensor gt = Tensor::from({1, 5}, std::vector<float>{0.2f, 0.25f, 4.9f, 5.0f, 0.1f});
  Tensor pred = Tensor::full({1, 5}, 1.0);
  DepthMetrics m = evaluate_depth(pred, gt, kVoidRange);
  CHECK(m.n_pixels == 2);
  CHECK(m.mae == doctest::Approx((750.0 + 3900.0) / 2).epsilon(1e-6));
  CHECK(evaluate_depth(pred, gt, EvalRange{0.0, 5.0}).n_pixels == 4);
  // In float64 the double 0.2 is below 0.2f's double value, so the first pixel counts there.
  CHECK(evaluate_depth(pred.to(DType::F64), gt.to(DType::F64), kVoidRange).n_pixels == 3);
  EvalRange r = parse_eval_range("0.5,10");
  CHECK(r.min_depth == 0.5);
  CHECK(r.max_depth == 10.0);
  CHECK(parse_eval_range("void").max_depth == 5.0);
  CHECK(parse_eval_range("kitti").max_depth == 100.0);
  CHECK_THROWS_WITH_AS(parse_eval_range("5,1"), doctest::Contains("'5,1'"), std::invalid_argument);
  CHECK_THROWS_AS(parse_eval_range("abc"), std::invalid_argument);
  // No counted pixel: NaN metrics, skipped by the summary.
  DepthMetrics none = evaluate_depth(pred, Tensor::zeros({1, 5}), kVoidRange);
  CHECK(none.n_pixels == 0);
  CHECK(std::isnan(none.mae));
}

TEST_CASE("per-image averaging, std (ddof 0) and skipped images") {
  DepthMetrics a, b, empty;
  a.mae = 10, a.rmse = 20, a.imae = 1, a.irmse = 2, a.n_pixels = 100;
  b.mae = 30, b.rmse = 40, b.imae = 3, b.irmse = 6, b.n_pixels = 1;  // per image, not per pixel
  empty.n_pixels = 0;
  MetricSummary s = summarize({a, b, empty});
  CHECK(s.n_images == 2);
  CHECK(s.n_skipped == 1);
  CHECK(s.mean.mae == 20.0);
  CHECK(s.mean.rmse == 30.0);
  CHECK(s.mean.imae == 2.0);
  CHECK(s.mean.irmse == 4.0);
  CHECK(s.std.mae == 10.0);
  CHECK(s.std.irmse == 2.0);
}

TEST_CASE("bad predictions: zero gives infinite inverse metrics (counted), NaN and size mismatch throw") {
  Tensor gt = Tensor::from({1, 2}, std::vector<float>{1.f, 2.f});
  DepthMetrics m = evaluate_depth(Tensor::from({1, 2}, std::vector<float>{0.f, 2.f}), gt, kKittiRange);
  CHECK(m.n_nonpositive == 1);
  CHECK(std::isinf(m.imae));
  CHECK(m.mae == 500.0);
  CHECK_THROWS_WITH_AS(evaluate_depth(Tensor::from({1, 2}, std::vector<float>{std::nanf(""), 2.f}), gt, kKittiRange),
                       doctest::Contains("not finite"), std::invalid_argument);
  CHECK_THROWS_WITH_AS(evaluate_depth(Tensor::zeros({2, 1}), gt, kKittiRange), doctest::Contains("differ in size"),
                       std::invalid_argument);
  Tensor mask;
  Tensor e = abs_error_map(Tensor::from({1, 2}, std::vector<float>{1.5f, 2.f}), gt, kKittiRange, &mask);
  CHECK(e.at({0, 0}) == 0.5);
  CHECK(mask.at({0, 1}) == 1.0);
}

TEST_CASE("colour map: endpoints, clamping, masked and non-finite pixels are black") {
  Rgb8 lo = colormap_turbo(0.0), hi = colormap_turbo(1.0), mid = colormap_turbo(0.5);
  CHECK(lo.b > lo.r);   // dark blue
  CHECK(hi.r > hi.b);   // dark red
  CHECK(mid.g > 200);   // green-yellow in the middle
  CHECK(colormap_turbo(-3).r == lo.r);
  CHECK(colormap_turbo(7).r == hi.r);
  Tensor map = Tensor::from({1, 3}, std::vector<float>{0.f, 10.f, std::nanf("")});
  Tensor mask = Tensor::from({1, 3}, std::vector<float>{0.f, 1.f, 1.f});
  Image8 img = colorize(map, 0.0, 10.0, &mask);
  CHECK(img.W == 3);
  CHECK(img.px[0] == 0);
  CHECK(img.px[3] == hi.r);
  CHECK(img.px[6] + img.px[7] + img.px[8] == 0);
  CHECK_THROWS_AS(colorize(map, 1.0, 1.0), std::invalid_argument);
}

TEST_CASE("simulated sparse depth: counts, validity, spacing and determinism") {
  const int H = 60, W = 80;
  Tensor image = Tensor::zeros({H, W, 3}), depth = Tensor::full({H, W}, 2.0);
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x)
      for (int c = 0; c < 3; ++c) image.data<float>()[(y * W + x) * 3 + c] = ((x / 6 + y / 6) % 2) ? 200.f : 30.f;
  depth.data<float>()[0] = 0.f;
  const data::CornerOptions corners{.n_points = 40, .min_distance = 5};
  Tensor a = data::corner_sparse_depth(image, depth, corners), b = data::corner_sparse_depth(image, depth, corners);
  CHECK(a.to_vector() == b.to_vector());
  std::vector<int> pts;
  for (int i = 0; i < H * W; ++i)
    if (a.data<float>()[i] > 0) pts.push_back(i);
  CHECK(pts.size() == 40);
  for (std::size_t i = 0; i < pts.size(); ++i)
    for (std::size_t j = i + 1; j < pts.size(); ++j) {
      int dy = pts[i] / W - pts[j] / W, dx = pts[i] % W - pts[j] % W;
      CHECK(dx * dx + dy * dy >= 25);
    }
  Tensor u = simulate_uniform_sparse(depth, 100, 3);
  int n = 0;
  for (double v : u.to_vector()) n += v > 0;
  CHECK(n == 100);
  CHECK(u.data<float>()[0] == 0.f);
  Tensor l = simulate_lidar_sparse(depth, 10, 0.5, 1.0, 0);
  n = 0;
  for (double v : l.to_vector()) n += v > 0;
  CHECK(n == 10 * W);
  CHECK(l.data<float>()[5 * W + 3] == 0.f);  // nothing above half the height
}
