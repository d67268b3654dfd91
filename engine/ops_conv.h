#pragma once
// Convolution ops on NHWC activations with HWIO weights (kernels/conv2d.h for the exact math).
#include "engine/autograd.h"

namespace mondi {

struct Conv2dArgs {
  int stride = 1;
  int pad = -1;  // -1: ⌊k/2⌋ ("same" for odd k at stride 1)
  int groups = 1;
};

// x [N][H][W][Cin], w [KH][KW][Cin/groups][Cout] -> [N][Ho][Wo][Cout]; no bias.
// Gradients: dx = conv2d_backward_data(dy, w), dw = conv2d_backward_weights(x, dy).
Var conv2d(const Var& x, const Var& w, Conv2dArgs args = {});

// Depthwise-separable conv as the spec defines it (§1.4): depthwise k×k with `stride`
// (w_dw [KH][KW][1][C]), then pointwise 1×1 (w_pw [1][1][C][Cout]); no activation in between.
Var depthwise_separable_conv2d(const Var& x, const Var& w_dw, const Var& w_pw, int stride = 1);

}  // namespace mondi
