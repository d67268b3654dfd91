#pragma once
#include <string>

#include "engine/autograd.h"

namespace mondi {

// Batch normalisation in training mode over N,H,W of an NHWC tensor (PyTorch BatchNorm2d semantics):
//   y = γ (x − μ_B) / sqrt(σ²_B + eps) + β, σ²_B biased; running_mean/var (non-trainable buffers,
//   [C]) are updated in place with `momentum` using the unbiased variance (÷ (M − 1), M = N·H·W).
//   Gradients to x, γ, β. As in PyTorch, M = 1 (one value per channel) is an error; it names `layer`
//   and the input shape.
Var batch_norm_train(const Var& x, const Var& gamma, const Var& beta, Tensor running_mean,
                     Tensor running_var, double momentum = 0.1, double eps = 1e-5,
                     const std::string& layer = "batch_norm");

}  // namespace mondi
