#include <doctest/doctest.h>

#include <cmath>
#include <filesystem>
#include <set>

#include "data_fixture.h"
#include "engine/npy.h"
#include "train/data/augment.h"

using namespace mondi;
using namespace mondi::data;
using namespace mondi::data::testing;

namespace {

std::string fixture(const std::string& name) { return std::string(MONDI_SOURCE_DIR) + "/tests/fixtures/augment/" + name + ".npy"; }

bool same(const Tensor& a, const Tensor& b) { return a.shape() == b.shape() && a.to_vector() == b.to_vector(); }

// A synthetic in-memory sample (H×W, all fields) for augmentation tests.
Sample make_sample(int64_t H, int64_t W, uint64_t seed, bool stereo = true, int M = 2) {
  Sample s;
  s.index = int64_t(seed);
  s.image = test_image(H, W, seed * 4);
  s.image_prev = test_image(H, W, seed * 4 + 1);
  s.image_next = test_image(H, W, seed * 4 + 2);
  if (stereo) s.image_stereo = test_image(H, W, seed * 4 + 3);
  s.sparse_depth = test_depth(H, W, seed, 0.05);
  s.validity = validity_from_depth(s.sparse_depth);
  s.ground_truth = test_depth(H, W, seed + 77, 0.6);
  s.teachers = Tensor::empty({M, H, W});
  for (int m = 0; m < M; ++m) {
    Tensor t = test_depth(H, W, seed + 100 + uint64_t(m), 1.0);
    for (int64_t i = 0; i < H * W; ++i) s.teachers.data<float>()[m * H * W + i] = t.data<float>()[i];
  }
  s.K = {500, 0, 320.5, 0, 510, 240.25, 0, 0, 1};
  s.image_path = "sample" + std::to_string(seed);
  return s;
}

// Sample copies share tensor storage; the photometric ops work in place, so tests compare against clones.
Sample deep_copy(const Sample& s) {
  Sample c = s;
  for (Tensor* t : {&c.image, &c.image_prev, &c.image_next, &c.image_stereo, &c.sparse_depth, &c.validity,
                    &c.ground_truth, &c.teachers})
    if (t->defined()) *t = t->clone();
  return c;
}

int64_t nonzeros(const Tensor& t) {
  int64_t n = 0;
  for (double v : t.to_vector()) n += v > 0;
  return n;
}

}  // namespace

TEST_CASE("photometric ops match the torch golden values exactly (uint8 truncation after each op)") {
  Tensor in = load_npy(fixture("input"));
  Tensor f = load_npy(fixture("factors"));
  const float fb = f.data<float>()[0], fc = f.data<float>()[1], fs = f.data<float>()[2];
  Tensor b = in.clone();
  adjust_brightness(b, fb);
  CHECK(same(b, load_npy(fixture("brightness"))));
  Tensor c = in.clone();
  adjust_contrast(c, fc);
  CHECK(same(c, load_npy(fixture("contrast"))));
  Tensor s = in.clone();
  adjust_saturation(s, fs);
  CHECK(same(s, load_npy(fixture("saturation"))));
  Tensor all = in.clone();
  adjust_brightness(all, fb);
  adjust_contrast(all, fc);
  adjust_saturation(all, fs);
  CHECK(same(all, load_npy(fixture("all"))));
  Tensor b12 = in.clone();
  adjust_brightness(b12, 1.2f);
  CHECK(same(b12, load_npy(fixture("brightness_1p2"))));
  Tensor c08 = in.clone();
  adjust_contrast(c08, 0.8f);
  CHECK(same(c08, load_npy(fixture("contrast_0p8"))));
}

TEST_CASE("photometric ops on hand-computed values") {
  // brightness 0.9f·10 = 8.99999976 rounds to 9.0f in float32 -> 9 (torch computes in float32);
  // 1.2f·255 clamps to 255; 0.8f·3 = 2.4 truncates to 2.
  Tensor img = Tensor::from({1, 3, 3}, std::vector<float>{10, 255, 3, 10, 255, 3, 10, 255, 3});
  Tensor a = img.clone();
  adjust_brightness(a, 0.9f);
  CHECK(a.to_vector() == std::vector<double>{9, 229, 2, 9, 229, 2, 9, 229, 2});
  Tensor b = img.clone();
  adjust_brightness(b, 1.2f);
  CHECK(b.to_vector() == std::vector<double>{12, 255, 3, 12, 255, 3, 12, 255, 3});
  // Saturation with f = 0 gives the truncated grey: 0.2989·10 + 0.587·255 + 0.114·3 = 153.016
  Tensor c = img.clone();
  adjust_saturation(c, 0.0f);
  CHECK(c.to_vector() == std::vector<double>(9, 153));
  // Contrast with f = 0 gives the float mean of the grey (153 everywhere) truncated.
  Tensor d = img.clone();
  adjust_contrast(d, 0.0f);
  CHECK(d.to_vector() == std::vector<double>(9, 153));
  // f = 1 is the identity for all three.
  Tensor e = test_image(4, 5, 3), e0 = e.clone();
  adjust_brightness(e, 1.0f);
  adjust_contrast(e, 1.0f);
  adjust_saturation(e, 1.0f);
  CHECK(same(e, e0));
}

TEST_CASE("crop: window content, intrinsics shift equal to the offset, 30% vertical random crops") {
  AugmentConfig cfg = AugmentConfig::none();
  cfg.crop_height = 10, cfg.crop_width = 12;
  Augmenter aug(cfg, 42);
  int vertical = 0, centred = 0;
  std::set<int64_t> xs;
  const int trials = 2000;
  for (int i = 0; i < trials; ++i) {
    AugmentDraws d = aug.draws(1, i, 31, 40, 1.0);
    CHECK(d.x0 >= 0);
    CHECK(d.x0 <= 40 - 12);
    xs.insert(d.x0);
    if (d.vertical_random) {
      ++vertical;
      CHECK(d.y0 >= 0);
      CHECK(d.y0 <= 31 - 10);
    } else {
      ++centred;
      CHECK(d.y0 == (31 - 10) / 2);
    }
  }
  CHECK(xs.size() == 29);  // every x0 in 0..28 occurs
  CHECK(double(vertical) / trials == doctest::Approx(0.30).epsilon(0.15));  // ±0.045

  for (int64_t i = 0; i < 6; ++i) {
    Sample s = make_sample(31, 40, uint64_t(i + 1));
    Sample orig = deep_copy(s);
    AugmentDraws d = aug.apply(s, 3, i, 1.0);
    CHECK(s.height() == 10);
    CHECK(s.width() == 12);
    CHECK(s.K[2] == orig.K[2] - double(d.x0));
    CHECK(s.K[5] == orig.K[5] - double(d.y0));
    CHECK(s.K[0] == orig.K[0]);
    CHECK(s.K[4] == orig.K[4]);
    for (int64_t y = 0; y < 10; y += 3)
      for (int64_t x = 0; x < 12; x += 5) {
        CHECK(s.image.at({y, x, 1}) == orig.image.at({y + d.y0, x + d.x0, 1}));
        CHECK(s.image_stereo.at({y, x, 2}) == orig.image_stereo.at({y + d.y0, x + d.x0, 2}));
        CHECK(s.sparse_depth.at({y, x}) == orig.sparse_depth.at({y + d.y0, x + d.x0}));
        CHECK(s.ground_truth.at({y, x}) == orig.ground_truth.at({y + d.y0, x + d.x0}));
        CHECK(s.teachers.at({1, y, x}) == orig.teachers.at({1, y + d.y0, x + d.x0}));
      }
  }
  CHECK_THROWS_WITH_AS(aug.draws(1, 0, 9, 40, 1.0), "augment: crop 10x12 is larger than the image 9x40",
                       std::invalid_argument);
}

TEST_CASE("one photometric factor per sample across all its views") {
  AugmentConfig cfg = AugmentConfig::none();
  cfg.brightness = cfg.contrast = cfg.saturation = true;
  Augmenter aug(cfg, 7);
  int fired = 0;
  for (int64_t i = 0; i < 40; ++i) {
    Sample s = make_sample(6, 7, uint64_t(i + 1));
    // identical views must stay identical
    s.image_prev = s.image.clone(), s.image_next = s.image.clone(), s.image_stereo = s.image.clone();
    Sample orig = deep_copy(s);
    AugmentDraws d = aug.apply(s, 1, i, 1.0);
    CHECK(same(s.image, s.image_prev));
    CHECK(same(s.image, s.image_next));
    CHECK(same(s.image, s.image_stereo));
    // and equal the ops applied with the drawn factors
    Tensor want = orig.image.clone();
    if (d.brightness) adjust_brightness(want, d.brightness_factor);
    if (d.contrast) adjust_contrast(want, d.contrast_factor);
    if (d.saturation) adjust_saturation(want, d.saturation_factor);
    CHECK(same(s.image, want));
    CHECK(d.brightness_factor >= 0.8f);
    CHECK(d.brightness_factor <= 1.2f);
    fired += d.brightness + d.contrast + d.saturation;
  }
  CHECK(fired > 30);  // expectation 60 of 120
  CHECK(fired < 90);
  // p_aug = 0 closes the gate: nothing changes
  Sample s = make_sample(6, 7, 3);
  Sample orig = deep_copy(s);
  for (int e = 0; e < 20; ++e) {
    AugmentDraws d = aug.apply(s, e, 3, 0.0);
    CHECK_FALSE(d.gate);
  }
  CHECK(same(s.image, orig.image));
}

TEST_CASE("random point removal: count floor(rho n), mean fraction, validity updated or stale") {
  AugmentConfig cfg = AugmentConfig::none();
  cfg.remove_points = true;
  cfg.remove_range = {0.60, 0.95};
  Augmenter aug(cfg, 99);
  double sum_fraction = 0;
  int fired = 0;
  const int trials = 600;
  for (int64_t i = 0; i < trials; ++i) {
    Sample s = make_sample(60, 80, uint64_t(i % 7 + 1), false, 1);  // ~240 sparse points
    const int64_t n = nonzeros(s.sparse_depth), n_gt = nonzeros(s.ground_truth);
    Sample orig = deep_copy(s);
    AugmentDraws d = aug.apply(s, 2, i, 1.0);
    if (!d.remove) {
      CHECK(same(s.sparse_depth, orig.sparse_depth));
      continue;
    }
    ++fired;
    CHECK(d.remove_fraction >= 0.60f);
    CHECK(d.remove_fraction <= 0.95f);
    CHECK(nonzeros(s.sparse_depth) == n - int64_t(d.remove_fraction * float(n)));
    CHECK(nonzeros(s.ground_truth) == n_gt - int64_t(d.remove_fraction * float(n_gt)));
    sum_fraction += double(n - nonzeros(s.sparse_depth)) / double(n);
    CHECK(same(s.validity, validity_from_depth(s.sparse_depth)));  // corrected default
    // surviving points keep their values
    for (int64_t k = 0; k < s.sparse_depth.numel(); ++k) {
      float v = s.sparse_depth.data<float>()[k];
      if (v > 0) CHECK(v == orig.sparse_depth.data<float>()[k]);
    }
  }
  CHECK(double(fired) / trials == doctest::Approx(0.5).epsilon(0.12));
  CHECK(sum_fraction / fired == doctest::Approx(0.775).epsilon(0.03));

  // The removal subsets of sparse depth and GT are independent draws.
  Tensor a = Tensor::full({50, 50}, 1.0), b = Tensor::full({50, 50}, 1.0);
  Augmenter dummy(cfg, 1);
  remove_random_points(a, 0.5f, Rng(5, stream_id("x", 1)));
  remove_random_points(b, 0.5f, Rng(5, stream_id("x", 2)));
  CHECK(nonzeros(a) == 1250);
  CHECK_FALSE(same(a, b));

  // Reference behaviour: the validity map keeps marking removed points.
  cfg.stale_validity = true;
  cfg.remove_prob = 1.0;
  Augmenter stale(cfg, 99);
  Sample s = make_sample(12, 16, 1, false, 1);
  Sample orig = deep_copy(s);
  stale.apply(s, 1, 0, 1.0);
  CHECK(nonzeros(s.sparse_depth) < nonzeros(orig.sparse_depth));
  CHECK(same(s.validity, orig.validity));

  // KITTI range.
  CHECK(AugmentConfig::kitti_reference().remove_range == std::array<double, 2>{0.20, 0.70});
}

TEST_CASE("KITTI swap: right camera as 0, everything flipped, cx mirrored only on request") {
  AugmentConfig cfg = AugmentConfig::none();
  cfg.random_swap = true;
  Augmenter aug(cfg, 5);
  int swaps = 0;
  for (int64_t i = 0; i < 400; ++i) swaps += aug.swap(1, i);
  CHECK(double(swaps) / 400 == doctest::Approx(0.5).epsilon(0.15));
  int64_t i = 0;
  while (!aug.swap(1, i)) ++i;

  Sample s = make_sample(5, 6, 2);
  s.has_pose = true;
  s.T_to_prev = {1, 0, 0, 0.3, 0, 1, 0, 0.1, 0, 0, 1, -0.2, 0, 0, 0, 1};
  s.T_to_next = s.T_to_prev;
  Sample orig = deep_copy(s);
  CHECK_THROWS_AS(aug.apply(s, 1, i, 1.0), std::logic_error);  // loaded as stream 0 but the draw swaps
  s.stream = 1;
  AugmentDraws d = aug.apply(s, 1, i, 1.0);
  CHECK(d.swap);
  CHECK(s.flipped);
  CHECK(s.image.at({2, 0, 1}) == orig.image.at({2, 5, 1}));
  CHECK(s.image_prev.at({4, 1, 0}) == orig.image_prev.at({4, 4, 0}));
  CHECK(s.image_stereo.at({0, 2, 2}) == orig.image_stereo.at({0, 3, 2}));
  CHECK(s.sparse_depth.at({3, 1}) == orig.sparse_depth.at({3, 4}));
  CHECK(s.teachers.at({1, 3, 0}) == orig.teachers.at({1, 3, 5}));
  CHECK(s.K[2] == orig.K[2]);  // reference: cx not mirrored
  CHECK(s.T_to_prev[3] == -0.3);  // mirrored geometry: x translation negated
  CHECK(s.T_to_prev[7] == 0.1);

  cfg.mirror_cx = true;
  Augmenter mirror(cfg, 5);
  Sample m = deep_copy(orig);
  m.stream = 1;
  mirror.apply(m, 1, i, 1.0);
  CHECK(m.K[2] == 5.0 - orig.K[2]);
}

TEST_CASE("augmentation is a pure function of (seed, epoch, index)") {
  AugmentConfig cfg = AugmentConfig::void_reference();
  cfg.crop_height = 8, cfg.crop_width = 9;
  Augmenter a(cfg, 1234), b(cfg, 1234), c(cfg, 1235);
  int differ_seed = 0, differ_epoch = 0;
  for (int64_t i = 0; i < 20; ++i) {
    Sample s1 = make_sample(14, 17, uint64_t(i + 1)), s2 = deep_copy(s1), s3 = deep_copy(s1), s4 = deep_copy(s1);
    a.apply(s1, 4, i, 1.0);
    b.apply(s2, 4, i, 1.0);
    c.apply(s3, 4, i, 1.0);
    a.apply(s4, 5, i, 1.0);
    CHECK(same(s1.image, s2.image));
    CHECK(same(s1.sparse_depth, s2.sparse_depth));
    CHECK(same(s1.ground_truth, s2.ground_truth));
    CHECK(s1.K == s2.K);
    differ_seed += !same(s1.image, s3.image) || !same(s1.sparse_depth, s3.sparse_depth);
    differ_epoch += !same(s1.image, s4.image) || !same(s1.sparse_depth, s4.sparse_depth);
  }
  CHECK(differ_seed >= 15);
  CHECK(differ_epoch >= 15);
}
