#include "model/sparse_to_dense_pool.h"

#include <algorithm>
#include <limits>
#include <stdexcept>

#include "engine/ops.h"

namespace mondi::model {

namespace {

// out[i·os] = max(in[(i−r)·is .. (i+r)·is]) over the in-range samples, i in [0, n); window k = 2r+1.
// van Herk/Gil-Werman: on the line padded by r (−∞) each side, blocks of k hold prefix maxima g and
// suffix maxima h; the window starting at j is max(h[j], g[j+k−1]).
template <class T>
void running_max(const T* in, int64_t is, T* out, int64_t os, int n, int r, std::vector<T>& g, std::vector<T>& h) {
  const int k = 2 * r + 1, L = n + 2 * r;
  const T lo = -std::numeric_limits<T>::infinity();
  g.resize(L);
  h.resize(L);
  auto at = [&](int j) { return j < r || j >= r + n ? lo : in[int64_t(j - r) * is]; };
  for (int j = 0; j < L; ++j) g[j] = (j % k == 0) ? at(j) : std::max(g[j - 1], at(j));
  for (int j = L - 1; j >= 0; --j) h[j] = (j % k == k - 1 || j == L - 1) ? at(j) : std::max(h[j + 1], at(j));
  for (int i = 0; i < n; ++i) out[int64_t(i) * os] = std::max(h[i], g[i + k - 1]);
}

// out (channel c of [N][H][W][C]) = s×s stride-1 max pool of t [N][H][W].
template <class T>
void max_pool_same(const T* t, int N, int H, int W, int s, T* out, int C, int c) {
  const int r = s / 2;
  std::vector<T> rows(std::size_t(N) * H * W);
#pragma omp parallel for schedule(static)
  for (int64_t line = 0; line < int64_t(N) * H; ++line) {
    std::vector<T> g, h;
    running_max(t + line * W, 1, rows.data() + line * W, 1, W, r, g, h);
  }
#pragma omp parallel for schedule(static)
  for (int64_t line = 0; line < int64_t(N) * W; ++line) {
    std::vector<T> g, h;
    int64_t n = line / W, x = line % W;
    running_max(rows.data() + n * H * W + x, W, out + (n * H * W + x) * C + c, int64_t(W) * C, H, r, g, h);
  }
}

template <class T>
Tensor pyramid(const Tensor& zt, const std::vector<int>& mins, const std::vector<int>& maxs) {
  const int N = int(zt.dim(0)), H = int(zt.dim(1)), W = int(zt.dim(2));
  const int C = int(mins.size() + maxs.size());
  const int64_t P = int64_t(N) * H * W;
  const T* z = zt.data<T>();
  Tensor out = Tensor::empty({N, H, W, C}, zt.dtype());
  T* o = out.data<T>();
  std::vector<T> flagged(P);
  for (int64_t i = 0; i < P; ++i) flagged[i] = z[i] == T(0) ? T(-999) : -z[i];
  int c = 0;
  for (int s : mins) {
    max_pool_same(flagged.data(), N, H, W, s, o, C, c);
    for (int64_t i = 0; i < P; ++i) {
      T v = -o[i * C + c];
      o[i * C + c] = v == T(999) ? T(0) : v;
    }
    ++c;
  }
  for (int s : maxs) max_pool_same(z, N, H, W, s, o, C, c++);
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
  for (const Conv& c : pool_convs_) y = activate(c(y), act_, slope_);
  y = concat({y, sparse_depth, validity}, -1);
  return activate(conv_(y), act_, slope_);
}

}  // namespace mondi::model
