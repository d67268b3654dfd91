#include "engine/ops_conv.h"

#include <optional>
#include <stdexcept>
#include <type_traits>
#include <vector>

#include "engine/dispatch.h"
#include "engine/op_profile.h"
#include "engine/sample_scope.h"
#include "kernels/conv2d.h"
#include "kernels/conv2d_upsampled.h"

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

// Profile names (engine/op_profile.h) by kernel class and pass; each pass does 2·macs FLOPs.
enum ConvPass { kForward, kBackwardData, kBackwardWeights };
const char* profile_name(const kernels::ConvGeom& g, ConvPass pass) {
  static const char* const names[4][3] = {
      {"conv3x3.forward", "conv3x3.backward_data", "conv3x3.backward_weights"},
      {"conv1x1.forward", "conv1x1.backward_data", "conv1x1.backward_weights"},
      {"depthwise.forward", "depthwise.backward_data", "depthwise.backward_weights"},
      {"conv_kxk.forward", "conv_kxk.backward_data", "conv_kxk.backward_weights"}};
  const int cls = g.depthwise() ? 2 : g.KH == 1 && g.KW == 1 ? 1 : g.KH == 3 && g.KW == 3 ? 0 : 3;
  return names[cls][pass];
}

// The shape that splits a class's profile by layer: "NxHxW Cin>Cout s<stride>" (e.g. "1x448x576 64>12 s1"),
// then the kernel size unless it is the class's own, and the groups if there are several (null while
// profiling is off).
const char* profile_detail(const kernels::ConvGeom& g) {
  if (!op_profiling()) return nullptr;
  std::string d = std::to_string(g.N) + "x" + std::to_string(g.H) + "x" + std::to_string(g.W) + " " +
                  std::to_string(g.Cin) + ">" + std::to_string(g.Cout) + " s" + std::to_string(g.stride);
  const bool own_size = !g.depthwise() && g.KH == g.KW && (g.KH == 1 || g.KH == 3);
  if (!own_size) d += " k" + std::to_string(g.KH) + "x" + std::to_string(g.KW);
  if (g.groups > 1) d += " g" + std::to_string(g.groups);
  return profile_intern(d);
}

// g = dy ⊙ φ'(y), φ' read from the sign of y (slope ≥ 0). The output's gradient is dropped once its
// record has run (engine/autograd.cpp), so when nothing else shares its storage it is masked in place
// rather than into a new full-size tensor.
Tensor activation_masked(const Tensor& gy_out, const Tensor& y, const ConvActivation& act) {
  if (!act.active()) return gy_out;
  const double neg = act.kind == ConvActivation::Kind::Leaky ? act.slope : 0.0;
  Tensor masked = gy_out.sole_owner() ? gy_out : Tensor::empty(gy_out.shape(), gy_out.dtype());
  dispatch(gy_out.dtype(), [&](auto t) {
    using T = decltype(t);
    const T* py = y.data<T>();
    const T* pg = gy_out.data<T>();
    T* pm = masked.data<T>();
    const int64_t n = masked.numel();
    const T d_neg = T(neg);
#pragma omp parallel for schedule(static)
    for (int64_t i = 0; i < n; ++i) pm[i] = py[i] > T(0) ? pg[i] : pg[i] * d_neg;
    return 0;
  });
  return masked;
}

void check_activation(const ConvActivation& act, const char* op) {
  if (act.kind == ConvActivation::Kind::Leaky && !(act.slope >= 0))
    throw std::invalid_argument(std::string(op) + ": fused leaky ReLU needs a slope >= 0");
}

const char* op_name(bool upsampled, const ConvActivation& act) {
  static const char* const names[2][3] = {{"conv2d", "conv2d_relu", "conv2d_leaky_relu"},
                                          {"conv2d_upsampled", "conv2d_upsampled_relu", "conv2d_upsampled_leaky_relu"}};
  const int col = act.kind == ConvActivation::Kind::None ? 0 : act.kind == ConvActivation::Kind::ReLU ? 1 : 2;
  return names[upsampled][col];
}

// The sample scope a conv's weight gradient is formed in, if any; its input must hold the scope's samples.
std::optional<SampleBatch> conv_sample_scope(int N, const char* op) {
  const SampleBatch* b = current_sample_batch();
  if (!b) return std::nullopt;
  if (N != b->slice.size())
    throw std::invalid_argument(std::string(op) + ": input has " + std::to_string(N) + " samples, the sample scope " +
                                std::to_string(b->slice.size()));
  return *b;
}
}  // namespace

// y = φ(x ⋆ w);  g = dy ⊙ φ'(y);  dx += g ⋆ᵀ w;  dw += xᵀ ⋆ g  (kernels/conv2d.h). float64 runs the
// reference kernels. Inside a SampleScope, dw is formed per sample and summed over the whole batch in
// the fixed tree (engine/sample_scope.h).
Var conv2d(const Var& x, const Var& w, Conv2dArgs args) {
  const kernels::ConvGeom g = geometry(x, w, args);
  const char* detail = profile_detail(g);
  const ProfileScope prof(profile_name(g, kForward), ProfilePhase::Forward, 2 * g.macs(), detail);
  const ConvActivation act = args.act;
  check_activation(act, "conv2d");
  Tensor y = Tensor::empty({g.N, g.Ho(), g.Wo(), g.Cout}, x.dtype());
  run_kernel(x.dtype(), [&](auto t, auto fast) {
    using T = decltype(t);
    if constexpr (fast) {
      kernels::conv2d_forward(g, x.value().data<T>(), w.value().data<T>(), y.data<T>(), act);
    } else {
      kernels::conv2d_forward_ref(g, x.value().data<T>(), w.value().data<T>(), y.data<T>());
      kernels::apply_epilogue_ref(act, y.data<T>(), y.numel());
    }
  });
  const char* name = op_name(false, act);
  const std::optional<SampleBatch> scope = conv_sample_scope(g.N, "conv2d");
  Var out = record_op(name, y, {x, w}, [x, w, g, y, act, scope, detail](const Tensor& gy_out) {
    const Tensor gy = activation_masked(gy_out, y, act);
    if (scope && w.requires_grad()) {
      const ProfileScope prof(profile_name(g, kBackwardWeights), ProfilePhase::Backward, 2 * g.macs(), detail);
      run_kernel(gy.dtype(), [&](auto t, auto fast) {
        using T = decltype(t);
        kernels::ConvGeom one = g;
        one.N = 1;
        const int64_t n = g.N, len = g.w_size();
        // Pool-allocated (engine/allocator.h), so a training loop reuses the memory instead of faulting it in.
        Tensor parts_t = Tensor::zeros({n, len}, gy.dtype()), total_t = Tensor::empty({len}, gy.dtype());
        T* parts = parts_t.data<T>();
        T* total = total_t.data<T>();
        for (int64_t k = 0; k < n; ++k) {
          const T* xk = x.value().data<T>() + k * one.x_size();
          const T* gk = gy.data<T>() + k * one.y_size();
          if constexpr (fast)
            kernels::conv2d_backward_weights(one, xk, gk, parts + k * len);
          else
            kernels::conv2d_backward_weights_ref(one, xk, gk, parts + k * len);
        }
        sum_over_samples(*scope, parts, len, total);
        T* dw = w.grad().data<T>();
        for (int64_t i = 0; i < len; ++i) dw[i] += total[i];
      });
    }
    const bool per_sample_w = scope.has_value();
    run_kernel(gy.dtype(), [&](auto t, auto fast) {
      using T = decltype(t);
      const T *px = x.value().data<T>(), *pw = w.value().data<T>(), *pg = gy.data<T>();
      if (x.requires_grad()) {
        // A first gradient for x is written, not added to zeros: for a full-resolution map that saves
        // filling it and reading it back (0 + a = a, so the values are the same).
        const ProfileScope prof(profile_name(g, kBackwardData), ProfilePhase::Backward, 2 * g.macs(), detail);
        if constexpr (fast) {
          bool fresh = false;
          Tensor& gx = x.grad_for_write(fresh);
          kernels::conv2d_backward_data(g, pg, pw, gx.data<T>(), !fresh);
        } else {
          kernels::conv2d_backward_data_ref(g, pg, pw, x.grad().data<T>());
        }
      }
      if (w.requires_grad() && !per_sample_w) {
        const ProfileScope prof(profile_name(g, kBackwardWeights), ProfilePhase::Backward, 2 * g.macs(), detail);
        if constexpr (fast) kernels::conv2d_backward_weights(g, px, pg, w.grad().data<T>());
        else kernels::conv2d_backward_weights_ref(g, px, pg, w.grad().data<T>());
      }
    });
  });
  // The forward has read x; a concatenation or upsampling is remade when the backward reads it.
  if (out.requires_grad()) x.drop_rebuildable();
  return out;
}

// y = φ(up₂(x) ⋆ w) by output phases (kernels/conv2d_upsampled.h), stacked: the 2×2, pad-1 convolution of
// x with ws (the four phase kernels side by side in 4·Cout output channels), scattered to the outputs
// (2i + a, 2j + b). Backward: g = dy ⊙ φ'(y), gathered into the stacked layout gs; dx += gs ⋆ᵀ ws, and
// dw += Aᵀ(xᵀ ⋆ gs) with A the stacked-weight map. Inside a SampleScope the stacked weight gradient is formed
// per sample and summed in the fixed tree.
Var conv2d_upsampled(const Var& x, const Var& w, ConvActivation act) {
  check_rank(x.value(), 4, "conv2d_upsampled input (NHWC)");
  check_rank(w.value(), 4, "conv2d_upsampled weight (HWIO)");
  if (x.dtype() != w.dtype()) throw std::invalid_argument("conv2d_upsampled: input and weight dtypes differ");
  if (w.dim(0) != 3 || w.dim(1) != 3 || w.dim(2) != x.dim(3))
    throw std::invalid_argument("conv2d_upsampled: weight " + shape_str(w.shape()) + " must be [3][3][" +
                                std::to_string(x.dim(3)) + "][Cout] for input " + shape_str(x.shape()));
  check_activation(act, "conv2d_upsampled");
  const int N = int(x.dim(0)), h = int(x.dim(1)), wd = int(x.dim(2)), Cin = int(x.dim(3)), Cout = int(w.dim(3));
  if (N < 1 || h < 1 || wd < 1 || Cin < 1 || Cout < 1)
    throw std::invalid_argument("conv2d_upsampled: empty input " + shape_str(x.shape()) + " or weight " +
                                shape_str(w.shape()));
  kernels::ConvGeom g;  // the stacked phases: a 2×2 convolution of x with padding 1, (h+1)×(w+1)×4·Cout outputs
  g.N = N, g.H = h, g.W = wd, g.Cin = Cin, g.Cout = 4 * Cout;
  g.KH = g.KW = 2, g.stride = 1, g.pad = 1;
  const char* detail = op_profiling() ? profile_intern(std::to_string(N) + "x" + std::to_string(h) + "x" +
                                                       std::to_string(wd) + " " + std::to_string(Cin) + ">" +
                                                       std::to_string(Cout) + " up2")
                                      : nullptr;
  const double flops = 2 * g.macs();
  const ProfileScope prof("conv3x3_up2.forward", ProfilePhase::Forward, flops, detail);
  const DType dt = x.dtype();
  Tensor ws = Tensor::empty({2, 2, Cin, 4 * Cout}, dt), y = Tensor::empty({N, 2 * h, 2 * wd, Cout}, dt);
  run_kernel(dt, [&](auto t, auto fast) {
    using T = decltype(t);
    Tensor ys = Tensor::empty({N, h + 1, wd + 1, 4 * Cout}, dt);
    kernels::upsampled_stacked_weights(Cin, Cout, w.value().data<T>(), ws.data<T>());
    if constexpr (fast) {
      kernels::conv2d_forward(g, x.value().data<T>(), ws.data<T>(), ys.data<T>(), act);
    } else {
      kernels::conv2d_forward_ref(g, x.value().data<T>(), ws.data<T>(), ys.data<T>());
      kernels::apply_epilogue_ref(act, ys.data<T>(), ys.numel());
    }
    kernels::upsampled_scatter(N, h, wd, Cout, ys.data<T>(), y.data<T>());
  });
  const std::optional<SampleBatch> scope = conv_sample_scope(N, "conv2d_upsampled");
  Var out = record_op(op_name(true, act), y, {x, w}, [x, w, g, ws, y, act, scope, detail, flops](const Tensor& gy_out) {
    const Tensor gy = activation_masked(gy_out, y, act);
    const int N = g.N, h = g.H, wd = g.W, Cout = g.Cout / 4;
    const int64_t len = g.w_size();
    const int64_t one_x = g.x_size() / N, one_y = g.y_size() / N;
    run_kernel(gy.dtype(), [&](auto t, auto fast) {
      using T = decltype(t);
      const T *px = x.value().data<T>(), *pws = ws.data<T>();
      Tensor gs_t = Tensor::empty({N, h + 1, wd + 1, 4 * Cout}, gy.dtype());
      T* gs = gs_t.data<T>();
      kernels::upsampled_gather(N, h, wd, Cout, gy.data<T>(), gs);
      if (w.requires_grad()) {
        const ProfileScope prof("conv3x3_up2.backward_weights", ProfilePhase::Backward, flops, detail);
        // The stacked weight gradient: [N][2][2][Cin][4·Cout] per sample inside a sample scope, else one.
        Tensor dws_t = Tensor::zeros({scope ? N : 1, len}, gy.dtype());
        T* dws = dws_t.data<T>();
        kernels::ConvGeom one = g;
        if (scope) one.N = 1;
        for (int k = 0; k < (scope ? N : 1); ++k) {
          const T* xk = px + k * one_x;
          const T* gk = gs + k * one_y;
          if constexpr (fast) kernels::conv2d_backward_weights(one, xk, gk, dws + k * len);
          else kernels::conv2d_backward_weights_ref(one, xk, gk, dws + k * len);
        }
        Tensor total_t;
        const T* total = dws;
        if (scope) {
          total_t = Tensor::empty({len}, gy.dtype());
          sum_over_samples(*scope, dws, len, total_t.data<T>());
          total = total_t.data<T>();
        }
        kernels::upsampled_stacked_weights_adjoint(g.Cin, Cout, total, w.grad().data<T>());
      }
      if (x.requires_grad()) {
        const ProfileScope prof("conv3x3_up2.backward_data", ProfilePhase::Backward, flops, detail);
        if constexpr (fast) {
          // A first gradient for x is written, not added to zeros (as in conv2d).
          bool fresh = false;
          T* dx = x.grad_for_write(fresh).template data<T>();
          kernels::conv2d_backward_data(g, gs, pws, dx, !fresh);
        } else {
          kernels::conv2d_backward_data_ref(g, gs, pws, x.grad().template data<T>());
        }
      }
    });
  });
  if (out.requires_grad()) x.drop_rebuildable();
  return out;
}

Var depthwise_separable_conv2d(const Var& x, const Var& w_dw, const Var& w_pw, int stride, ConvActivation act) {
  if (w_dw.dim(2) != 1 || w_dw.dim(3) != x.dim(3))
    throw std::invalid_argument("depthwise_separable_conv2d: depthwise weight " + shape_str(w_dw.shape()) +
                                " must be [KH][KW][1][C] with C = " + std::to_string(x.dim(3)));
  Var d = conv2d(x, w_dw, {stride, -1, int(x.dim(3))});
  return conv2d(d, w_pw, {1, 0, 1, act});
}

}  // namespace mondi
