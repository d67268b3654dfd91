#include "engine/ops_maxpool.h"

#include <memory>
#include <stdexcept>
#include <vector>

#include "engine/dispatch.h"
#include "engine/op_profile.h"
#include "kernels/maxpool2d.h"

namespace mondi {

Var max_pool2d(const Var& x, int k, int stride, int pad) {
  const ProfileScope prof("max_pool2d");
  check_rank(x.value(), 4, "max_pool2d");
  kernels::PoolGeom g{int(x.dim(0)), int(x.dim(1)), int(x.dim(2)), int(x.dim(3)), k, stride, pad};
  if (k < 1 || stride < 1 || pad < 0 || 2 * pad > k || g.Ho() < 1 || g.Wo() < 1)
    throw std::invalid_argument("max_pool2d: invalid window k=" + std::to_string(k) + " stride=" +
                                std::to_string(stride) + " pad=" + std::to_string(pad) + " for " + shape_str(x.shape()));
  Tensor y = Tensor::empty({g.N, g.Ho(), g.Wo(), g.C}, x.dtype());
  auto arg = std::make_shared<std::vector<int32_t>>(y.numel());
  dispatch(x.dtype(), [&](auto t) {
    using T = decltype(t);
    kernels::maxpool2d_forward(g, x.value().data<T>(), y.data<T>(), arg->data());
  });
  return record_op("max_pool2d", y, {x}, [x, g, arg](const Tensor& gy) {
    if (!x.requires_grad()) return;
    dispatch(gy.dtype(), [&](auto t) {
      using T = decltype(t);
      kernels::maxpool2d_backward(g, gy.data<T>(), arg->data(), x.grad().data<T>());
    });
  });
}

}  // namespace mondi
