#pragma once
// Autograd ops for the photometric terms of docs/reference-behaviour.md §Photometric (kernels/ssim.h, kernels/photometric.h).
// float32 runs the fast kernels, float64 the reference kernels (gradient checks). Images are NHWC.
#include "engine/autograd.h"
#include "kernels/ssim.h"

namespace mondi {

// Structural residual s [N][H][W][1] of images a, b [N][H][W][C] (3x3 box SSIM, reflection padding);
// default score Σ_ch clamp((1 − SSIM)/2, 0, 1), or the paper's mean_ch (1 − SSIM). Gradients to both.
Var ssim_residual(const Var& a, const Var& b, kernels::SsimScore mode = kernels::SsimScore::ReferenceClampedSum);

// Colour residual c [N][H][W][1] = Σ_ch |a − b|; gradients to both (sign(0) = 0).
Var color_l1(const Var& a, const Var& b);

// ℓ_sm (shape [1]) of depth d [N][H][W][1]: edge weights from `image` [N][H][W][C] and the optional
// per-pixel weight map `weight` [N][H][W][1] (1 − Q; undefined = 1). Gradient to d only.
Var smoothness_loss(const Var& d, const Tensor& image, const Tensor& weight = Tensor());

// ℓ_sz (shape [1]) = mean_n [Σ v|d − z| / Σ v] over d, z, v [N][H][W][1]; images with Σ v = 0 add 0.
// Also the normalised distillation L1 of docs/reference-behaviour.md §Losses with v = w(p). Gradient to d only.
Var sparse_l1_loss(const Var& d, const Tensor& z, const Tensor& v);

}  // namespace mondi
