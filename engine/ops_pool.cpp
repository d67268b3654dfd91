#include "engine/ops_pool.h"

#include <memory>
#include <vector>

#include "engine/dispatch.h"
#include "engine/op_profile.h"
#include "kernels/pool.h"

namespace mondi {

namespace {

// y = pool_s(x), arg recorded per output; dx(arg(p)) += dy(p).
Var pool_op(const char* name, kernels::PoolKind kind, const Var& x, int s) {
  const ProfileScope prof(name);
  check_rank(x.value(), 4, name);
  const int N = int(x.dim(0)), H = int(x.dim(1)), W = int(x.dim(2)), C = int(x.dim(3));
  Tensor y = Tensor::empty(x.shape(), x.dtype());
  // Source indices are only kept when a backward will need them (the S2D pools run on data).
  const bool need_arg = grad_enabled() && x.requires_grad();
  auto arg = std::make_shared<std::vector<int32_t>>(need_arg ? x.numel() : 0);
  int32_t* ap = need_arg ? arg->data() : nullptr;
  run_kernel(x.dtype(), [&](auto t, auto fast) {
    using T = decltype(t);
    if constexpr (fast) kernels::pool2d_forward(kind, N, H, W, C, s, x.value().data<T>(), y.data<T>(), ap);
    else kernels::pool2d_forward_ref(kind, N, H, W, C, s, x.value().data<T>(), y.data<T>(), ap);
  });
  return record_op(name, y, {x}, [x, arg, N, H, W, C, s](const Tensor& gy) {
    if (!x.requires_grad() || arg->empty()) return;
    run_kernel(gy.dtype(), [&](auto t, auto fast) {
      using T = decltype(t);
      if constexpr (fast) kernels::pool2d_backward(N, H, W, C, s, arg->data(), gy.data<T>(), x.grad().data<T>());
      else kernels::pool2d_backward_ref(N, H, W, C, arg->data(), gy.data<T>(), x.grad().data<T>());
    });
  });
}

}  // namespace

Var max_pool_stride1(const Var& x, int s) { return pool_op("max_pool_stride1", kernels::PoolKind::Max, x, s); }

Var min_nonzero_pool(const Var& x, int s) { return pool_op("min_nonzero_pool", kernels::PoolKind::MinNonZero, x, s); }

}  // namespace mondi
