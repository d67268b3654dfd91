// Teacher selection and the monitor on constructed teachers: a textured slanted plane seen from three
// cameras (exact depth, exact poses); each teacher equals the truth except in its own corrupted
// region, and all of them are wrong in one region. The distilled depth must equal the truth almost
// everywhere, and the monitor must drop where every teacher is wrong.
#include <doctest/doctest.h>
#include <omp.h>

#include <algorithm>
#include <cmath>
#include <cstring>

#include "train/ensemble.h"

using namespace mondi;
using namespace mondi::train;

namespace {

constexpr int H = 48, W = 64;
constexpr double F = 60, CX = 31.5, CY = 23.5;

// Plane Z = 2 + 0.4·Y in camera-t coordinates; world = camera t. Texture is a function of (X, Y).
double texture(double X, double Y) {
  return 0.5 + 0.22 * std::sin(9.0 * X + 1.3) * std::cos(7.0 * Y) + 0.18 * std::sin(23.0 * X - 17.0 * Y);
}

// Renders the image seen by a camera at world position (tx, 0, 0) (pure translation), and the depth.
void render(double tx, Tensor& img, Tensor* depth, int n) {
  for (int v = 0; v < H; ++v)
    for (int u = 0; u < W; ++u) {
      const double dx = (u - CX) / F, dy = (v - CY) / F;  // ray (dx, dy, 1) from camera centre (tx,0,0)
      const double Z = 2.0 / (1.0 - 0.4 * dy);             // Z = 2 + 0.4·Y with Y = dy·Z
      const double X = tx + dx * Z, Y = dy * Z;
      const double t = texture(X, Y);
      for (int c = 0; c < 3; ++c) img.data<float>()[((int64_t(n) * H + v) * W + u) * 3 + c] = float(t * (0.8 + 0.1 * c));
      if (depth) depth->data<float>()[(int64_t(n) * H + v) * W + u] = float(Z);
    }
}

Tensor pose_translation(double tx) {  // T_{t→τ}: X_τ = X_t − (tx, 0, 0)
  Tensor T = Tensor::zeros({1, 4, 4});
  float* p = T.data<float>();
  p[0] = p[5] = p[10] = p[15] = 1;
  p[3] = float(-tx);
  return T;
}

bool in_rect(int u, int v, int u0, int u1, int v0, int v1) { return u >= u0 && u < u1 && v >= v0 && v < v1; }

}  // namespace

TEST_CASE("selection recovers the truth from teachers with disjoint errors; the monitor flags common errors") {
  Tensor It = Tensor::empty({1, H, W, 3}), Ip = Tensor::empty({1, H, W, 3}), In = Tensor::empty({1, H, W, 3});
  Tensor gt = Tensor::empty({1, H, W, 1});
  render(0.0, It, &gt, 0);
  render(0.15, Ip, nullptr, 0);
  render(-0.15, In, nullptr, 0);
  Tensor K = Tensor::from({1, 3, 3}, std::vector<float>{float(F), 0, float(CX), 0, float(F), float(CY), 0, 0, 1});

  // Corrupted regions (away from the borders, where views leave the image): teacher i is wrong in
  // its own block and all three are wrong in the shared block [40,52)x[18,30).
  const int blocks[3][4] = {{12, 24, 8, 20}, {26, 38, 26, 38}, {12, 24, 28, 40}};
  std::vector<Tensor> teachers;
  const float scale[3] = {1.35f, 0.7f, 1.5f};
  for (int i = 0; i < 3; ++i) {
    Tensor t = gt.clone();
    for (int v = 0; v < H; ++v)
      for (int u = 0; u < W; ++u)
        if (in_rect(u, v, blocks[i][0], blocks[i][1], blocks[i][2], blocks[i][3]) || in_rect(u, v, 40, 52, 18, 30))
          t.data<float>()[v * W + u] *= scale[i];
    teachers.push_back(t);
  }
  // A few hundred sparse points on the truth.
  Tensor z = Tensor::zeros({1, H, W, 1}), valid = Tensor::zeros({1, H, W, 1});
  for (int v = 2; v < H; v += 5)
    for (int u = 3; u < W; u += 6) {
      z.data<float>()[v * W + u] = gt.data<float>()[v * W + u];
      valid.data<float>()[v * W + u] = 1;
    }

  std::vector<EnsembleView> views(2);
  views[0].image = Ip;
  views[0].pose = pose_translation(0.15);
  views[1].image = In;
  views[1].pose = pose_translation(-0.15);

  EnsembleConfig cfg;
  cfg.overwrite_delta = 0;  // judge the selection itself
  EnsembleResult r = select_teachers(cfg, It, teachers, views, K, z, valid, 1, 0);
  REQUIRE(r.distilled.shape() == Shape{1, H, W, 1});
  int64_t n_right = 0, n_total = 0;
  double q_common = 0, q_else = 0;
  int64_t n_common = 0, n_else = 0;
  for (int v = 4; v < H - 4; ++v)
    for (int u = 6; u < W - 6; ++u) {
      const float d = r.distilled.data<float>()[v * W + u], g = gt.data<float>()[v * W + u];
      const float q = r.monitor.data<float>()[v * W + u];
      if (in_rect(u, v, 40, 52, 18, 30)) {
        q_common += q;
        ++n_common;
        continue;
      }
      ++n_total;
      n_right += std::abs(d - g) < 1e-6f * g;
      q_else += q;
      ++n_else;
    }
  const double frac = double(n_right) / double(n_total);
  MESSAGE("distilled == truth on " << 100 * frac << "% of the interior outside the common-error block");
  CHECK(frac > 0.95);
  q_common /= double(n_common);
  q_else /= double(n_else);
  MESSAGE("mean Q: common-error block " << q_common << ", elsewhere " << q_else);
  CHECK(q_common < q_else);
  CHECK(1 - q_common > 2 * (1 - q_else));  // the unsupervised weight is much larger where all fail
  // A teacher is (almost) never chosen inside its own corrupted block; β is in [0, 1).
  for (int i = 0; i < 3; ++i) {
    int64_t own = 0, n = 0;
    for (int v = blocks[i][2]; v < blocks[i][3]; ++v)
      for (int u = blocks[i][0]; u < blocks[i][1]; ++u, ++n) own += r.winner[v * W + u] == i;
    CHECK(own <= n / 20);
  }
  for (double b : r.beta) CHECK((b >= 0 && b < 1));

  SUBCASE("baselines") {
    EnsembleConfig m;
    m.method = EnsembleMethod::Mean;
    EnsembleResult rm = select_teachers(m, It, teachers, views, K, z, valid, 1, 0);
    const float mean0 = (teachers[0].data<float>()[0] + teachers[1].data<float>()[0] + teachers[2].data<float>()[0]) / 3;
    CHECK(rm.distilled.data<float>()[0] == doctest::Approx(mean0));
    CHECK(rm.unsup_weight.data<float>()[0] == 1.0f);
    m.method = EnsembleMethod::Median;
    EnsembleResult rd = select_teachers(m, It, teachers, views, K, z, valid, 1, 0);
    const int p = 20 * W + 45;  // inside the common block: g·1.35, g·0.7, g·1.5 -> median g·1.35
    CHECK(rd.distilled.data<float>()[p] == doctest::Approx(teachers[0].data<float>()[p]));
    m.method = EnsembleMethod::Single;
    m.single_teacher = 2;
    EnsembleResult rs = select_teachers(m, It, teachers, views, K, z, valid, 1, 0);
    CHECK(rs.wins[2] == H * W);
    m.method = EnsembleMethod::Random;
    EnsembleResult ra = select_teachers(m, It, teachers, views, K, z, valid, 1, 7);
    EnsembleResult rb = select_teachers(m, It, teachers, views, K, z, valid, 1, 7);
    CHECK(ra.winner[0] == rb.winner[0]);
  }
  SUBCASE("warm-up without views: one random teacher, E = 0.05") {
    EnsembleResult w = select_teachers(cfg, It, teachers, {}, K, z, valid, 1, 3);
    CHECK(w.warmup);
    CHECK(w.monitor.data<float>()[100] == doctest::Approx(std::exp(-0.1 * 0.05)));
    EnsembleConfig big = cfg;  // a large λ with --ensemble_warmup_error 0.005/λ keeps the warm-up's Q
    big.lambda = 1e4;
    big.warmup_error = 0.005 / big.lambda;
    EnsembleResult wb = select_teachers(big, It, teachers, {}, K, z, valid, 1, 3);
    CHECK(wb.monitor.data<float>()[100] == doctest::Approx(std::exp(-0.1 * 0.05)));
    CHECK(wb.unsup_weight.data<float>()[100] == doctest::Approx(1 - std::exp(-0.1 * 0.05)));
  }
  SUBCASE("sparse overwrite replaces close distilled values by the sparse depth") {
    EnsembleConfig o;
    o.method = EnsembleMethod::Single;
    o.single_teacher = 1;  // 0.7 × truth in its block
    Tensor zz = Tensor::zeros({1, H, W, 1}), vv = Tensor::zeros({1, H, W, 1});
    const int p = 30 * W + 30;  // inside teacher 1's block: d̄ = 0.7 g, far from z = g
    const int q = 5 * W + 5;    // outside: d̄ = g; put z = g + 0.1 (within 0.3 m)
    zz.data<float>()[p] = gt.data<float>()[p];
    zz.data<float>()[q] = gt.data<float>()[q] + 0.1f;
    vv.data<float>()[p] = vv.data<float>()[q] = 1;
    // The released code overwrites only in its mondi branch: a baseline keeps d̄ unless asked.
    EnsembleResult plain = select_teachers(o, It, teachers, views, K, zz, vv, 1, 0);
    CHECK(plain.distilled.data<float>()[q] == teachers[1].data<float>()[q]);
    o.overwrite_all_methods = true;
    EnsembleResult ro = select_teachers(o, It, teachers, views, K, zz, vv, 1, 0);
    CHECK(ro.distilled.data<float>()[q] == zz.data<float>()[q]);
    CHECK(ro.distilled.data<float>()[p] == teachers[1].data<float>()[p]);
    // The selecting method overwrites by default.
    EnsembleConfig m;  // mondi, default δ = 0.3 m
    EnsembleResult rm = select_teachers(m, It, teachers, views, K, zz, vv, 1, 0);
    CHECK(rm.distilled.data<float>()[q] == zz.data<float>()[q]);
  }
  SUBCASE("targets beyond --max_target_depth leave l_md and go to the unsupervised terms") {
    EnsembleConfig c = cfg;
    EnsembleResult full = select_teachers(c, It, teachers, views, K, z, valid, 1, 0);
    float cap = 0;  // the median distilled depth: about half the pixels are capped
    {
      std::vector<float> d(full.distilled.data<float>(), full.distilled.data<float>() + full.distilled.numel());
      std::nth_element(d.begin(), d.begin() + std::ptrdiff_t(d.size() / 2), d.end());
      cap = d[d.size() / 2];
    }
    c.max_target_depth = cap;
    EnsembleResult capped = select_teachers(c, It, teachers, views, K, z, valid, 1, 0);
    int64_t n = 0;
    for (int64_t p = 0; p < full.distilled.numel(); ++p) {
      const float d = full.distilled.data<float>()[p];
      if (d > cap) {
        ++n;
        CHECK(capped.distilled.data<float>()[p] == 0);
        CHECK(capped.monitor.data<float>()[p] == 0);
        CHECK(capped.unsup_weight.data<float>()[p] == 1);
      } else {
        CHECK(capped.distilled.data<float>()[p] == d);
        CHECK(capped.monitor.data<float>()[p] == full.monitor.data<float>()[p]);
      }
    }
    CHECK(n > 0);
    CHECK(capped.n_capped == n);
  }
  SUBCASE("1 and 2 threads select the same teachers, bit for bit") {
    auto same_bits = [](const Tensor& a, const Tensor& b) {
      return a.shape() == b.shape() && std::memcmp(a.raw(), b.raw(), a.bytes()) == 0;
    };
    const int saved = omp_get_max_threads();
    for (EnsembleMethod method : {EnsembleMethod::MonDi, EnsembleMethod::MonDiNoBeta, EnsembleMethod::Mean,
                                  EnsembleMethod::Median}) {
      EnsembleConfig c;
      c.method = method;
      c.max_target_depth = 2.3;  // below the plane's far edge (2.39 m), so the cap's count is exercised too
      c.overwrite_all_methods = true;
      c.combine = method == EnsembleMethod::MonDiNoBeta ? ViewCombine::Mean : ViewCombine::Min;
      omp_set_num_threads(1);
      const EnsembleResult one = select_teachers(c, It, teachers, views, K, z, valid, 1, 0);
      omp_set_num_threads(2);
      const EnsembleResult two = select_teachers(c, It, teachers, views, K, z, valid, 1, 0);
      CAPTURE(ensemble_method_name(method));
      CHECK(same_bits(one.distilled, two.distilled));
      CHECK(same_bits(one.error, two.error));
      CHECK(same_bits(one.monitor, two.monitor));
      CHECK(same_bits(one.unsup_weight, two.unsup_weight));
      CHECK(one.winner == two.winner);
      CHECK(one.wins == two.wins);
      CHECK(one.beta == two.beta);
      CHECK(one.n_capped == two.n_capped);
      CHECK(one.n_capped > 0);
    }
    omp_set_num_threads(saved);
  }
  CHECK_THROWS_WITH_AS(parse_ensemble_method("best"), doctest::Contains("--ensemble_method"), std::invalid_argument);
}
