// Gradients of the full training objective, term by term, checked numerically in double precision on
// a tiny input: d(ℓ)/d(depth) and d(ℓ)/d(pose vector) through reprojection, bilinear warping, SSIM,
// colour L1, smoothness and the distillation term.
#include <doctest/doctest.h>

#include "engine/gradcheck.h"
#include "engine/ops.h"
#include "engine/ops_geometry.h"
#include "train/losses.h"
#include "train/reconstruction.h"

using namespace mondi;
using namespace mondi::train;

namespace {

constexpr int N = 2, H = 7, W = 9;

struct Fixture {
  Tensor image_t = random_tensor({N, H, W, 3}, 1, 0.1, 0.9);
  Tensor image_p = random_tensor({N, H, W, 3}, 2, 0.1, 0.9);
  Tensor image_s = random_tensor({N, H, W, 3}, 3, 0.1, 0.9);
  Tensor K = Tensor::from({N, 3, 3}, std::vector<double>{8, 0, 4.1, 0, 7.5, 3.2, 0, 0, 1, 9, 0.2, 3.9, 0, 8.5, 2.9, 0, 0, 1});
  Tensor fb = Tensor::from({N, 2}, std::vector<double>{8.0, 0.3, 8.5, 0.25});
  Tensor sparse = Tensor::zeros({N, H, W, 1}, DType::F64), validity = Tensor::zeros({N, H, W, 1}, DType::F64);
  EnsembleResult ens;
  Fixture() {
    for (int i = 0; i < N * H * W; i += 5) {
      sparse.data<double>()[i] = 1.5 + 0.1 * (i % 7);
      validity.data<double>()[i] = 1;
    }
    ens.distilled = random_tensor({N, H, W, 1}, 4, 1.0, 3.0);
    ens.monitor = random_tensor({N, H, W, 1}, 5, 0.75, 1.0);
    ens.unsup_weight = ens.monitor.clone();
    double* u = ens.unsup_weight.data<double>();
    for (int64_t i = 0; i < ens.unsup_weight.numel(); ++i) u[i] = 1.0 - u[i];
  }
};

// total loss as a function of (depth, pose vector)
Var objective(const Fixture& fx, const LossConfig& cfg, const Var& depth, const Var& v) {
  std::vector<Reconstruction> recon;
  recon.push_back({reconstruct_temporal(depth, fx.image_p, fx.K, pose_from_axis_angle(v)), 1.0});
  recon.push_back({reconstruct_stereo(depth, fx.image_s, fx.fb), 0.7});
  return compute_loss(cfg, depth, fx.image_t, recon, fx.ens, fx.sparse, fx.validity, true).total;
}

void check_term(const char* name, LossConfig cfg) {
  Fixture fx;
  Tensor depth = random_tensor({N, H, W, 1}, 6, 1.0, 3.0);
  Tensor v = Tensor::from({N, 6}, std::vector<double>{0.02, -0.03, 0.01, 0.05, -0.02, 0.04,
                                                      -0.01, 0.02, 0.03, -0.04, 0.03, 0.02});
  auto r = gradcheck([&](const std::vector<Var>& in) { return objective(fx, cfg, in[0], in[1]); }, {depth, v}, 1e-6,
                     200, 11);
  INFO(name << ": max rel err " << r.max_rel_err << " (" << r.worst << ")");
  CHECK(r.accumulates);
  CHECK(r.max_rel_err < 1e-5);
}

LossConfig only(double md, double co, double st, double sm, double sz) {
  LossConfig c;
  c.w_ensemble_depth = md;
  c.w_color = co;
  c.w_structure = st;
  c.w_smoothness = sm;
  c.w_sparse_depth = sz;
  return c;
}

}  // namespace

TEST_CASE("gradient of each loss term w.r.t. depth and pose (float64 central differences)") {
  check_term("l_md (L1, per-image sum Q)", only(1, 0, 0, 0, 0));
  {
    LossConfig c = only(1, 0, 0, 0, 0);
    c.distill = DistillLoss::L2;
    c.norm = DistillNorm::AllPixels;
    check_term("l_md (L2, paper normalisation)", c);
    c.distill = DistillLoss::SmoothL1;
    check_term("l_md (smooth L1)", c);
  }
  check_term("l_co", only(0, 1, 0, 0, 0));
  check_term("l_st", only(0, 0, 1, 0, 0));
  {
    LossConfig c = only(0, 0, 1, 0, 0);
    c.score = kernels::SsimScore::PaperOneMinusMean;
    check_term("l_st (paper 1 - SSIM)", c);
  }
  check_term("l_sm", only(0, 0, 0, 1, 0));
  check_term("l_sz", only(0, 0, 0, 0, 1));
  check_term("total (reference weights + smoothness + sparse)", only(1, 0.15, 0.85, 0.1, 0.2));
}

TEST_CASE("l_md normalises per image by the sum of Q and ignores pixels with Q = 0") {
  // One image, two pixels: |d − d̄| = (1, 3), Q = (1, 0) -> ℓ = 1; the paper's variant -> (1·1 + 0·3)/2.
  Var d(Tensor::from({1, 1, 2, 1}, std::vector<double>{2, 5}), true);
  Tensor target = Tensor::from({1, 1, 2, 1}, std::vector<double>{1, 2});
  Tensor q = Tensor::from({1, 1, 2, 1}, std::vector<double>{1, 0});
  CHECK(distillation_loss(d, target, q, DistillLoss::L1, DistillNorm::PerImageSumQ).value().at({0}) == doctest::Approx(1.0));
  CHECK(distillation_loss(d, target, q, DistillLoss::L1, DistillNorm::AllPixels).value().at({0}) == doctest::Approx(0.5));
  CHECK(distillation_loss(d, target, q, DistillLoss::SmoothL1, DistillNorm::PerImageSumQ).value().at({0}) ==
        doctest::Approx(0.5));
  clear_tape();
}
