#include "train/losses.h"

#include <stdexcept>

#include "engine/ops.h"
#include "engine/ops_photometric.h"

namespace mondi::train {

DistillLoss parse_distill_loss(const std::string& s) {
  if (s == "l1") return DistillLoss::L1;
  if (s == "l2") return DistillLoss::L2;
  if (s == "smoothl1" || s == "smooth_l1") return DistillLoss::SmoothL1;
  throw std::invalid_argument("--loss_func_ensemble_depth: unknown loss '" + s + "' (l1, l2, smoothl1)");
}

namespace {

double value_of(const Var& v) { return v.value().to_vector()[0]; }

// Smooth L1 (Huber, β = 1): 0.5x² for |x| < 1, |x| − 0.5 otherwise, written as
// 0.5·min(|x|,1)² + (|x| − min(|x|,1)), which has the same value and gradient.
Var smooth_l1(const Var& x) {
  Var a = abs(x);
  Var m = clamp(a, -1.0, 1.0);  // gradient 1 for |x| < 1, else 0
  return add(mul_scalar(square(m), 0.5), sub(a, m));
}

// Σ_p over H, W, C of each image: [N][H][W][C] -> [N][1][1][1].
Var per_image_sum(const Var& x) { return sum(x, {1, 2, 3}); }

}  // namespace

Var distillation_loss(const Var& depth, const Tensor& target, const Tensor& weight, DistillLoss f, DistillNorm norm) {
  Var diff = sub(depth, constant(target));
  Var e = f == DistillLoss::L1 ? abs(diff) : f == DistillLoss::L2 ? square(diff) : smooth_l1(diff);
  Var we = mul(e, constant(weight));
  if (norm == DistillNorm::AllPixels) return mean(we);
  // Σ w per image; an image whose weights are all zero contributes 0 (its numerator is 0 too).
  const int64_t N = weight.dim(0), HW = weight.numel() / N;
  const Tensor w64 = weight.to(DType::F64);
  Tensor den = Tensor::empty({N, 1, 1, 1}, DType::F64);
  for (int64_t n = 0; n < N; ++n) {
    double s = 0;
    for (int64_t p = 0; p < HW; ++p) s += w64.data<double>()[n * HW + p];
    den.data<double>()[n] = s > 0 ? s : 1.0;
  }
  den = den.to(depth.dtype());
  return mean(div(per_image_sum(we), constant(den)));
}

LossTerms compute_loss(const LossConfig& cfg, const Var& depth, const Tensor& image_t,
                       const std::vector<Reconstruction>& recon, const EnsembleResult& ens, const Tensor& sparse,
                       const Tensor& validity, bool use_distillation) {
  LossTerms t;
  std::vector<Var> terms;
  if (use_distillation && cfg.w_ensemble_depth > 0) {
    Var md = distillation_loss(depth, ens.distilled, ens.monitor, cfg.distill, cfg.norm);
    t.md = value_of(md);
    terms.push_back(mul_scalar(md, cfg.w_ensemble_depth));
  }
  const Var w_unsup = constant(ens.unsup_weight);
  if (!recon.empty() && (cfg.w_color > 0 || cfg.w_structure > 0)) {
    const Var target = constant(image_t);
    Var C, S;
    for (const Reconstruction& r : recon) {
      Var c = mul_scalar(color_l1(r.image, target), r.weight);
      Var s = mul_scalar(ssim_residual(r.image, target, cfg.score), r.weight);
      C = C.defined() ? add(C, c) : c;
      S = S.defined() ? add(S, s) : s;
    }
    const double inv = 1.0 / double(recon.size());
    Var co = mean(mul(mul_scalar(C, inv), w_unsup));
    Var st = mean(mul(mul_scalar(S, inv), w_unsup));
    t.co = value_of(co);
    t.st = value_of(st);
    if (cfg.w_color > 0) terms.push_back(mul_scalar(co, cfg.w_color));
    if (cfg.w_structure > 0) terms.push_back(mul_scalar(st, cfg.w_structure));
  }
  if (cfg.w_smoothness > 0) {
    Var sm = smoothness_loss(depth, image_t, ens.unsup_weight);
    t.sm = value_of(sm);
    terms.push_back(mul_scalar(sm, cfg.w_smoothness));
  }
  if (cfg.w_sparse_depth > 0) {
    Var sz = distillation_loss(depth, sparse, validity, DistillLoss::L1, DistillNorm::PerImageSumQ);
    t.sz = value_of(sz);
    terms.push_back(mul_scalar(sz, cfg.w_sparse_depth));
  }
  if (terms.empty()) throw std::invalid_argument("compute_loss: every loss term is disabled (all weights are 0)");
  t.total = terms[0];
  for (size_t i = 1; i < terms.size(); ++i) t.total = add(t.total, terms[i]);
  t.total_value = value_of(t.total);
  return t;
}

}  // namespace mondi::train
