#include "engine/ops_conv.h"

#include <stdexcept>

#include "kernels/conv2d.h"

namespace mondi {

namespace {
kernels::ConvGeom geometry(const Var& x, const Var& w, const Conv2dArgs& a) {
  check_rank(x.value(), 4, "conv2d input (NHWC)");
  check_rank(w.value(), 4, "conv2d weight (HWIO)");
  if (x.dtype() != w.dtype()) throw std::invalid_argument("conv2d: input and weight dtypes differ");
  kernels::ConvGeom g;
  g.N = int(x.dim(0));
  g.H = int(x.dim(1));
  g.W = int(x.dim(2));
  g.Cin = int(x.dim(3));
  g.KH = int(w.dim(0));
  g.KW = int(w.dim(1));
  g.Cout = int(w.dim(3));
  g.stride = a.stride;
  g.groups = a.groups;
  g.pad = a.pad < 0 ? g.KH / 2 : a.pad;
  if (w.dim(2) * a.groups != x.dim(3))
    throw std::invalid_argument("conv2d: weight " + shape_str(w.shape()) + " expects " +
                                std::to_string(w.dim(2) * a.groups) + " input channels, input " + shape_str(x.shape()) +
                                " has " + std::to_string(x.dim(3)));
  g.validate();
  return g;
}
}  // namespace

// y = x ⋆ w;  dx += dy ⋆ᵀ w;  dw += xᵀ ⋆ dy  (kernels/conv2d.h). float64 runs the reference kernels.
Var conv2d(const Var& x, const Var& w, Conv2dArgs args) {
  const kernels::ConvGeom g = geometry(x, w, args);
  Tensor y = Tensor::empty({g.N, g.Ho(), g.Wo(), g.Cout}, x.dtype());
  if (x.dtype() == DType::F32)
    kernels::conv2d_forward(g, x.value().data<float>(), w.value().data<float>(), y.data<float>());
  else
    kernels::conv2d_forward_ref(g, x.value().data<double>(), w.value().data<double>(), y.data<double>());
  return record_op("conv2d", y, {x, w}, [x, w, g](const Tensor& gy) {
    if (gy.dtype() == DType::F32) {
      if (x.requires_grad()) kernels::conv2d_backward_data(g, gy.data<float>(), w.value().data<float>(), x.grad().data<float>());
      if (w.requires_grad())
        kernels::conv2d_backward_weights(g, x.value().data<float>(), gy.data<float>(), w.grad().data<float>());
    } else {
      if (x.requires_grad())
        kernels::conv2d_backward_data_ref(g, gy.data<double>(), w.value().data<double>(), x.grad().data<double>());
      if (w.requires_grad())
        kernels::conv2d_backward_weights_ref(g, x.value().data<double>(), gy.data<double>(), w.grad().data<double>());
    }
  });
}

Var depthwise_separable_conv2d(const Var& x, const Var& w_dw, const Var& w_pw, int stride) {
  if (w_dw.dim(2) != 1 || w_dw.dim(3) != x.dim(3))
    throw std::invalid_argument("depthwise_separable_conv2d: depthwise weight " + shape_str(w_dw.shape()) +
                                " must be [KH][KW][1][C] with C = " + std::to_string(x.dim(3)));
  Var d = conv2d(x, w_dw, {stride, -1, int(x.dim(3))});
  return conv2d(d, w_pw, {1, 0, 1});
}

}  // namespace mondi
