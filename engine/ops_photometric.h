#pragma once
// Photometric and depth-regularisation ops (autograd wrappers of kernels/ssim.h, kernels/photometric.h).
// API declared by the lead for the trainer; implemented by helper "photometric" in
// engine/ops_photometric.cpp (additions welcome, please keep these signatures).
#include "engine/autograd.h"
#include "kernels/ssim.h"

namespace mondi {

// Structural residual map s [N][H][W][1] between x and y [N][H][W][C] (spec §3.3); gradients to both.
Var ssim_residual(const Var& x, const Var& y,
                  kernels::SsimScore score = kernels::SsimScore::ReferenceClampedSum);

// Colour residual c [N][H][W][1] = Σ_ch |a − b|; gradients to both.
Var color_l1(const Var& a, const Var& b);

// Edge-aware smoothness ℓ_sm (scalar [1]) of depth d [N][H][W][1] with image [N][H][W][C] and an
// optional per-pixel weight (e.g. 1 − Q, [N][H][W][1]; undefined Tensor = 1); gradient to d only.
Var smoothness_loss(const Var& depth, const Tensor& image, const Tensor& weight = Tensor());

// Per-image normalised weighted L1 (spec §3.5/§3.6): (1/N) Σ_n Σ_p w|d − z| / Σ_p w  (scalar [1]);
// gradient to d only (z and w constant).
Var weighted_l1_loss(const Var& depth, const Tensor& target, const Tensor& weight);

}  // namespace mondi
