#pragma once
// The training objective (docs/reference-behaviour.md §Photometric, §Losses; paper eq. 6-9):
//   L = w_md ℓ_md + w_co ℓ_co + w_st ℓ_st + w_sm ℓ_sm + w_sz ℓ_sz
//   ℓ_md = (1/N) Σ_n Σ_p Q|d̂ − d̄| / Σ_p Q          (code; the paper: mean over all pixels of Q|d̂ − d̄|)
//   ℓ_co = mean_{N·H·W} (1−Q)·C,  C = mean_τ w_τ Σ_ch |Î_τ − I_t|
//   ℓ_st = mean_{N·H·W} (1−Q)·S,  S = mean_τ w_τ s(Î_τ, I_t)
//   ℓ_sm = edge-aware first-order smoothness weighted by (1−Q);  ℓ_sz = (1/N) Σ_n Σ_p v|d̂ − z| / Σ_p v
// Q, (1 − Q) and d̄ are constants (no gradient through selection and monitor).
#include <string>
#include <vector>

#include "engine/autograd.h"
#include "kernels/ssim.h"
#include "train/ensemble.h"

namespace mondi::train {

enum class DistillLoss { L1, L2, SmoothL1 };
enum class DistillNorm { PerImageSumQ, AllPixels };  // code; paper
DistillLoss parse_distill_loss(const std::string& s);  // l1, l2, smoothl1

struct LossConfig {
  double w_ensemble_depth = 1.0;  // w_md
  double w_color = 0.15;          // w_co (the paper's w_ph)
  double w_structure = 0.85;      // w_st
  double w_smoothness = 0.0;      // w_sm (code 0.0; paper 0.1)
  double w_sparse_depth = 0.0;    // w_sz
  double w_stereo = 1.0, w_monocular = 1.0;
  DistillLoss distill = DistillLoss::L1;
  DistillNorm norm = DistillNorm::PerImageSumQ;
  kernels::SsimScore score = kernels::SsimScore::ReferenceClampedSum;
};

// One reconstruction Î_τ of I_t and its view weight w_τ.
struct Reconstruction {
  Var image;
  double weight = 1.0;
};

struct LossTerms {
  Var total;
  double md = 0, co = 0, st = 0, sm = 0, sz = 0, total_value = 0;
};

LossTerms compute_loss(const LossConfig& cfg, const Var& depth, const Tensor& image_t,
                       const std::vector<Reconstruction>& recon, const EnsembleResult& ens, const Tensor& sparse,
                       const Tensor& validity, bool use_distillation);

// ℓ_md alone (exposed for tests): per-image Σ w·f(d̂ − d̄) / Σ w, or the paper's mean over all pixels.
Var distillation_loss(const Var& depth, const Tensor& target, const Tensor& weight, DistillLoss f, DistillNorm norm);

}  // namespace mondi::train
