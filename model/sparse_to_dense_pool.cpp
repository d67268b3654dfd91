#include "model/sparse_to_dense_pool.h"

#include <stdexcept>
#include <type_traits>
#include <vector>

#include "engine/ops.h"
#include "kernels/pool.h"

namespace mondi::model {

namespace {

// Channel c of out [N][H][W][C] = the s×s stride-1 pool of z [N][H][W] (kernels/pool.h: max, or the
// smallest non-zero value — the reference's −999 trick for depths < 999). float runs the fast kernel.
template <class T>
void pool_into(kernels::PoolKind kind, const T* z, int N, int H, int W, int s, T* out, int C, int c,
               std::vector<T>& tmp) {
  if constexpr (std::is_same_v<T, float>) kernels::pool2d_forward(kind, N, H, W, 1, s, z, tmp.data(), nullptr);
  else kernels::pool2d_forward_ref(kind, N, H, W, 1, s, z, tmp.data(), nullptr);
  for (std::size_t i = 0; i < tmp.size(); ++i) out[i * C + c] = tmp[i];
}

template <class T>
Tensor pyramid(const Tensor& zt, const std::vector<int>& mins, const std::vector<int>& maxs) {
  const int N = int(zt.dim(0)), H = int(zt.dim(1)), W = int(zt.dim(2));
  const int C = int(mins.size() + maxs.size());
  Tensor out = Tensor::empty({N, H, W, C}, zt.dtype());
  std::vector<T> tmp(std::size_t(N) * H * W);
  int c = 0;
  for (int s : mins) pool_into(kernels::PoolKind::MinNonZero, zt.data<T>(), N, H, W, s, out.data<T>(), C, c++, tmp);
  for (int s : maxs) pool_into(kernels::PoolKind::Max, zt.data<T>(), N, H, W, s, out.data<T>(), C, c++, tmp);
  return out;
}

}  // namespace

Tensor s2d_pool_pyramid(const Tensor& z, const std::vector<int>& min_sizes, const std::vector<int>& max_sizes) {
  if (z.rank() != 4 || z.dim(3) != 1)
    throw std::invalid_argument("s2d_pool_pyramid: sparse depth must be [N][H][W][1], got " + shape_str(z.shape()));
  for (int s : min_sizes)
    if (s < 1 || s % 2 == 0) throw std::invalid_argument("s2d_pool_pyramid: pool sizes must be odd");
  for (int s : max_sizes)
    if (s < 1 || s % 2 == 0) throw std::invalid_argument("s2d_pool_pyramid: pool sizes must be odd");
  return z.dtype() == DType::F32 ? pyramid<float>(z, min_sizes, max_sizes) : pyramid<double>(z, min_sizes, max_sizes);
}

SparseToDensePool::SparseToDensePool(ParamBuilder& b, const DepthNetConfig& cfg, const std::string& prefix)
    : min_sizes_(cfg.min_pool_sizes),
      max_sizes_(cfg.max_pool_sizes),
      act_(cfg.activation),
      slope_(cfg.leaky_slope),
      filters_(cfg.s2d_filters) {
  int cin = int(min_sizes_.size() + max_sizes_.size());
  for (int i = 0; i < cfg.s2d_convs; ++i) {
    b.block(prefix + ".pool_convs." + std::to_string(i));
    pool_convs_.push_back(make_conv(b, prefix + ".pool_convs." + std::to_string(i), 1, cin, filters_, 1));
    cin = filters_;
  }
  b.block(prefix + ".conv");
  conv_ = make_conv(b, prefix + ".conv", 3, filters_ + 2, filters_, 1);
}

Var SparseToDensePool::forward(const Var& sparse_depth, const Var& validity) const {
  check_same_shape(sparse_depth.value(), validity.value(), "SparseToDensePool: validity vs sparse depth");
  Var y = constant(s2d_pool_pyramid(sparse_depth.value(), min_sizes_, max_sizes_));
  for (const Conv& c : pool_convs_) y = c(y, act_, slope_);
  y = concat({y, sparse_depth, validity}, -1);
  return conv_(y, act_, slope_);
}

}  // namespace mondi::model
