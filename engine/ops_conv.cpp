#include "engine/ops_conv.h"

#include <optional>
#include <stdexcept>
#include <type_traits>
#include <vector>

#include "engine/dispatch.h"
#include "engine/op_profile.h"
#include "engine/sample_scope.h"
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
}  // namespace

// y = φ(x ⋆ w);  g = dy ⊙ φ'(y);  dx += g ⋆ᵀ w;  dw += xᵀ ⋆ g  (kernels/conv2d.h). float64 runs the
// reference kernels. Inside a SampleScope, dw is formed per sample and summed over the whole batch in
// the fixed tree (engine/sample_scope.h).
Var conv2d(const Var& x, const Var& w, Conv2dArgs args) {
  const kernels::ConvGeom g = geometry(x, w, args);
  const char* detail = profile_detail(g);
  const ProfileScope prof(profile_name(g, kForward), ProfilePhase::Forward, 2 * g.macs(), detail);
  const ConvActivation act = args.act;
  if (act.kind == ConvActivation::Kind::Leaky && !(act.slope >= 0))
    throw std::invalid_argument("conv2d: fused leaky ReLU needs a slope >= 0");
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
  const char* name = act.kind == ConvActivation::Kind::None   ? "conv2d"
                     : act.kind == ConvActivation::Kind::ReLU ? "conv2d_relu"
                                                              : "conv2d_leaky_relu";
  std::optional<SampleBatch> scope;
  if (const SampleBatch* b = current_sample_batch()) {
    if (g.N != b->slice.size())
      throw std::invalid_argument("conv2d: input has " + std::to_string(g.N) + " samples, the sample scope " +
                                  std::to_string(b->slice.size()));
    scope = *b;
  }
  Var out = record_op(name, y, {x, w}, [x, w, g, y, act, scope, detail](const Tensor& gy_out) {
    Tensor masked;
    if (act.active()) {
      const double neg = act.kind == ConvActivation::Kind::Leaky ? act.slope : 0.0;
      // The output's gradient is dropped once this record has run (engine/autograd.cpp), so when nothing
      // else shares its storage it is masked in place rather than into a new full-size tensor.
      masked = gy_out.sole_owner() ? gy_out : Tensor::empty(gy_out.shape(), gy_out.dtype());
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
    }
    const Tensor& gy = act.active() ? masked : gy_out;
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

Var depthwise_separable_conv2d(const Var& x, const Var& w_dw, const Var& w_pw, int stride, ConvActivation act) {
  if (w_dw.dim(2) != 1 || w_dw.dim(3) != x.dim(3))
    throw std::invalid_argument("depthwise_separable_conv2d: depthwise weight " + shape_str(w_dw.shape()) +
                                " must be [KH][KW][1][C] with C = " + std::to_string(x.dim(3)));
  Var d = conv2d(x, w_dw, {stride, -1, int(x.dim(3))});
  return conv2d(d, w_pw, {1, 0, 1, act});
}

}  // namespace mondi
