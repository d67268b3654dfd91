#pragma once
// The blind ensemble: per-pixel teacher selection and the monitor (docs/reference-behaviour.md §Ensemble; paper §3).
//
// For teachers d_1..d_M and views τ (temporal with pose T_{t→τ}, or stereo with f·B):
//   P_{i,τ}(x) = structural residual between I_t and I_τ warped into t with depth d_i
//   P_i(x)     = min_τ P_{i,τ}(x)                   (code; the paper: mean over τ)
//   Z_i        = (1/HW) Σ_x 1[z̃>0]·|d_i − z̃|/z̃     (code: relative error on the 3×3 min-dilated sparse
//                map z̃, mean over all pixels; the paper: Σ_{x∈Ω_z} Σ_{y∈N_k(x)} |d_i(y) − z(x)| / (k²|Ω_z|))
//   β_i        = 1 − exp(−α Z_i)                   (per image and teacher; 1 for "mondi without β")
//   E_i = β_i P_i,  idx(x) = argmin_i E_i(x) (first index wins ties),  d̄ = d_idx,  E = E_idx
//   d̄(x) := z(x) where v(x) = 1 and |d̄ − z| < δ (0.3 m)   (selecting methods only, as the released code)
//   Q(x) = 1[d̄>0]·exp(−λE(x)),  unsupervised weight 1 − Q   (λ = 0: Q = 1[d̄>0], weight 1)
// Before any view is available (the warm-up), one random teacher serves the whole batch with E ≡ 0.05.
// Everything here is computed without gradient: d̄, Q and the weights are constants for backprop.
#include <cstdint>
#include <string>
#include <vector>

#include "engine/tensor.h"
#include "kernels/ssim.h"

namespace mondi::train {

enum class EnsembleMethod { MonDi, MonDiNoBeta, Mean, Median, Random, Single, None };
enum class ViewCombine { Min, Mean };                   // code: Min; paper: Mean
enum class SparseDeviation { RelativeDilated, AbsoluteWindow };  // code; paper

EnsembleMethod parse_ensemble_method(const std::string& s);  // mondi, mondi_no_beta, mean, median, random, single, none
const char* ensemble_method_name(EnsembleMethod m);

struct EnsembleConfig {
  EnsembleMethod method = EnsembleMethod::MonDi;
  double alpha = 1.0;             // w_sparse_select_ensemble (code's VOID value; paper 0.1, KITTI 0.001)
  double lambda = 0.1;            // w_ensemble_temperature
  double overwrite_delta = 0.3;   // metres; ≤ 0 disables the sparse overwrite
  // The released code overwrites d̄ with z only for its selecting (mondi) method; the baselines (mean,
  // median, random, single) get no sparse supervision from d̄. true extends the overwrite to them.
  bool overwrite_all_methods = false;
  // Valid range of a distillation target (metres; 0 = no cap, as the reference). Where d̄ exceeds it
  // (a depth camera's far returns, carried by every teacher) the pixel gets Q = 0: it leaves ℓ_md and
  // falls to the unsupervised terms with weight 1.
  double max_target_depth = 0;
  int dilate_kernel = 3;          // k of the sparse min-dilation / the paper's neighbourhood
  ViewCombine combine = ViewCombine::Min;
  kernels::SsimScore score = kernels::SsimScore::ReferenceClampedSum;
  SparseDeviation deviation = SparseDeviation::RelativeDilated;
  int single_teacher = 0;         // for EnsembleMethod::Single
  double warmup_error = 0.05;
};

struct EnsembleView {
  enum class Kind { Temporal, Stereo } kind = Kind::Temporal;
  Tensor image;  // I_τ [N][H][W][3] in [0,1]
  Tensor pose;   // Temporal: T_{t→τ} [N][4][4]
  Tensor fb;     // Stereo: focal·baseline [N]
};

struct EnsembleResult {
  Tensor distilled;      // d̄ [N][H][W][1]
  Tensor error;          // E [N][H][W][1]
  Tensor monitor;        // Q [N][H][W][1]   (weight of ℓ_md)
  Tensor unsup_weight;   // [N][H][W][1]     (weight of ℓ_co, ℓ_st, ℓ_sm: 1 − Q, or 1 when λ = 0)
  std::vector<int32_t> winner;   // [N·H·W] selected teacher, −1 where no single teacher was chosen
  std::vector<int64_t> wins;     // pixels won per teacher (selection statistics)
  std::vector<double> beta;      // [N][M]
  bool warmup = false;           // true when no view was available
  int64_t n_capped = 0;          // pixels whose target exceeded max_target_depth (dropped)
};

// teachers: M tensors [N][H][W][1]; image_t [N][H][W][3]; K [N][3][3]; sparse z, validity v [N][H][W][1].
// `views` may be empty (warm-up). `random_key` (e.g. the global step) keys the random-teacher draw.
EnsembleResult select_teachers(const EnsembleConfig& cfg, const Tensor& image_t, const std::vector<Tensor>& teachers,
                               const std::vector<EnsembleView>& views, const Tensor& K, const Tensor& sparse,
                               const Tensor& validity, uint64_t seed, uint64_t random_key);

// P_{i,τ} for one teacher depth and one view: [N][H][W][1] (exposed for tests and summaries).
Tensor view_residual(const Tensor& image_t, const Tensor& depth, const EnsembleView& view, const Tensor& K,
                     kernels::SsimScore score);

}  // namespace mondi::train
