#pragma once
// Convolution ops on NHWC activations with HWIO weights (kernels/conv2d.h for the exact math).
#include "engine/autograd.h"
#include "kernels/epilogue.h"

namespace mondi {

using ConvActivation = kernels::Epilogue;  // none, ReLU or leaky ReLU with slope ≥ 0

struct Conv2dArgs {
  int stride = 1;
  int pad = -1;  // -1: ⌊k/2⌋ ("same" for odd k at stride 1)
  int groups = 1;
  ConvActivation act = {};  // fused: the op returns y = φ(x ⋆ w)
};

// x [N][H][W][Cin], w [KH][KW][Cin/groups][Cout] -> y = φ(x ⋆ w) [N][Ho][Wo][Cout]; no bias.
// Gradients: with g = dy ⊙ φ'(y) (φ' read from the sign of y), dx = conv2d_backward_data(g, w),
// dw = conv2d_backward_weights(x, g). Bit for bit the same as activating the unfused conv, and the
// pre-activation tensor is never stored.
Var conv2d(const Var& x, const Var& w, Conv2dArgs args = {});

// y = φ(up₂(x) ⋆ w): the 3×3, stride-1, pad-1 conv w [3][3][Cin][Cout] of x [N][h][w][Cin] upsampled 2× by
// nearest neighbour, y [N][2h][2w][Cout]. The same function as conv2d(resize_nearest(x, 2h, 2w), w,
// {1, 1, 1, act}) (up to rounding: the taps that read one pixel of x are summed first), in 4/9 of the
// multiply-adds and without the upsampled map (kernels/conv2d_upsampled.h).
Var conv2d_upsampled(const Var& x, const Var& w, ConvActivation act = {});

// Depthwise-separable conv as docs/reference-behaviour.md §Network defines it: depthwise k×k with `stride`
// (w_dw [KH][KW][1][C]), then pointwise 1×1 (w_pw [1][1][C][Cout]); no activation in between,
// `act` after the pointwise conv.
Var depthwise_separable_conv2d(const Var& x, const Var& w_dw, const Var& w_pw, int stride = 1,
                               ConvActivation act = {});

}  // namespace mondi
