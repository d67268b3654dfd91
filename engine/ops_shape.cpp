#include "engine/ops_shape.h"

#include <cstring>
#include <stdexcept>
#include <vector>

#include "engine/dispatch.h"
#include "engine/op_profile.h"

namespace mondi {
namespace {

int norm_axis(int axis, int rank, const char* what) {
  int a = axis < 0 ? axis + rank : axis;
  if (a < 0 || a >= rank)
    throw std::invalid_argument(std::string(what) + ": axis " + std::to_string(axis) + " out of range for rank " +
                                std::to_string(rank));
  return a;
}

// View a tensor as [outer][axis][inner] around `axis`.
void split_dims(const Shape& s, int axis, int64_t& outer, int64_t& inner) {
  outer = 1;
  inner = 1;
  for (int i = 0; i < axis; ++i) outer *= s[i];
  for (size_t i = axis + 1; i < s.size(); ++i) inner *= s[i];
}

// dst[o][dst_off + k][i] (+)= src[o][src_off + k][i] for k < len.
void copy_block(const Tensor& src, int64_t src_axis, int64_t src_off, Tensor& dst, int64_t dst_axis, int64_t dst_off,
                int64_t len, int64_t outer, int64_t inner, bool accumulate) {
  dispatch(src.dtype(), [&](auto t) {
    using T = decltype(t);
    const T* s = src.data<T>();
    T* d = dst.data<T>();
    const int64_t chunk = len * inner;
#pragma omp parallel for schedule(static) if (outer * chunk > 32768)
    for (int64_t o = 0; o < outer; ++o) {
      const T* sp = s + (o * src_axis + src_off) * inner;
      T* dp = d + (o * dst_axis + dst_off) * inner;
      if (accumulate)
        for (int64_t k = 0; k < chunk; ++k) dp[k] += sp[k];
      else
        std::memcpy(dp, sp, sizeof(T) * chunk);
    }
  });
}

// The pieces of a concatenation, each viewed as [outer][width_i] (width_i = its length on the axis ×
// inner), side by side in the output's rows of Σ width_i.
struct ConcatPieces {
  std::vector<int64_t> width, offset;
  int64_t outer = 0, row = 0;
};

// y[o][offset_i + k] = x_i[o][k]: one pass over y, row by row, all pieces of a row together (a
// channel concatenation's pieces are a few floats per pixel each, too short for a pass per piece).
template <class T>
void concat_forward(const ConcatPieces& p, const std::vector<const T*>& x, T* y) {
  const int64_t n = int64_t(x.size());
#pragma omp parallel for schedule(static) if (p.outer * p.row > 32768)
  for (int64_t o = 0; o < p.outer; ++o) {
    T* yo = y + o * p.row;
    for (int64_t i = 0; i < n; ++i) {
      const T* xo = x[std::size_t(i)] + o * p.width[std::size_t(i)];
      T* d = yo + p.offset[std::size_t(i)];
      for (int64_t k = 0; k < p.width[std::size_t(i)]; ++k) d[k] = xo[k];
    }
  }
}

// dx_i[o][k] (+)= g[o][offset_i + k] for the pieces with dx_i ≠ null: written where add_i is false (a
// fresh gradient), added otherwise; one pass over g.
template <class T>
void concat_backward(const ConcatPieces& p, const T* g, const std::vector<T*>& dx, const std::vector<char>& add) {
  const int64_t n = int64_t(dx.size());
#pragma omp parallel for schedule(static) if (p.outer * p.row > 32768)
  for (int64_t o = 0; o < p.outer; ++o) {
    const T* go = g + o * p.row;
    for (int64_t i = 0; i < n; ++i) {
      if (!dx[std::size_t(i)]) continue;
      const int64_t w = p.width[std::size_t(i)];
      T* d = dx[std::size_t(i)] + o * w;
      const T* s = go + p.offset[std::size_t(i)];
      if (add[std::size_t(i)])
        for (int64_t k = 0; k < w; ++k) d[k] += s[k];
      else
        for (int64_t k = 0; k < w; ++k) d[k] = s[k];
    }
  }
}

}  // namespace

Var concat(const std::vector<Var>& xs, int axis) {
  const ProfileScope prof("concat");
  if (xs.empty()) throw std::invalid_argument("concat: no inputs");
  const int r = xs[0].value().rank();
  const int a = norm_axis(axis, r, "concat");
  Shape out = xs[0].shape();
  out[a] = 0;
  for (auto& x : xs) {
    if (x.value().rank() != r || x.dtype() != xs[0].dtype())
      throw std::invalid_argument("concat: inputs differ in rank or dtype");
    for (int i = 0; i < r; ++i)
      if (i != a && x.shape()[i] != xs[0].shape()[i])
        throw std::invalid_argument("concat: shapes " + shape_str(xs[0].shape()) + " and " + shape_str(x.shape()) +
                                    " differ outside axis " + std::to_string(a));
    out[a] += x.shape()[a];
  }
  int64_t inner;
  ConcatPieces p;
  split_dims(out, a, p.outer, inner);
  for (auto& x : xs) {
    p.offset.push_back(p.row);
    p.width.push_back(x.shape()[a] * inner);
    p.row += p.width.back();
  }
  auto values = [xs, out, p] {
    Tensor y = Tensor::empty(out, xs[0].dtype());
    dispatch(y.dtype(), [&](auto t) {
      using T = decltype(t);
      std::vector<const T*> src;
      for (auto& x : xs) src.push_back(x.value().template data<T>());
      concat_forward(p, src, y.data<T>());
    });
    return y;
  };
  Var y = record_op("concat", values(), xs, [xs, p](const Tensor& g) {
    dispatch(g.dtype(), [&](auto t) {
      using T = decltype(t);
      // A gradient buffer met for the first time is written, not zeroed and added to (0 + g = g); an
      // input that appears twice gets its second piece added.
      std::vector<T*> dx;
      std::vector<char> add;
      for (auto& x : xs) {
        bool fresh = false;
        dx.push_back(x.requires_grad() ? x.grad_for_write(fresh).template data<T>() : nullptr);
        add.push_back(!fresh);
      }
      concat_backward(p, g.data<T>(), dx, add);
    });
  });
  if (y.requires_grad())
    y.impl()->rebuild = [values] {
      const ProfileScope remake("concat.remake", ProfilePhase::Backward);
      return values();
    };
  return y;
}

Var slice(const Var& x, int axis, int64_t start, int64_t length) {
  const ProfileScope prof("slice");
  const int a = norm_axis(axis, x.value().rank(), "slice");
  const Shape& s = x.shape();
  if (start < 0 || length < 0 || start + length > s[a])
    throw std::invalid_argument("slice: [" + std::to_string(start) + ", " + std::to_string(start + length) +
                                ") out of range for axis " + std::to_string(a) + " of " + shape_str(s));
  Shape out = s;
  out[a] = length;
  Tensor y = Tensor::empty(out, x.dtype());
  int64_t outer, inner;
  split_dims(s, a, outer, inner);
  copy_block(x.value(), s[a], start, y, length, 0, length, outer, inner, false);
  return record_op("slice", y, {x}, [x, a, start, length, outer, inner](const Tensor& g) {
    if (x.requires_grad()) copy_block(g, length, 0, x.grad(), x.shape()[a], start, length, outer, inner, true);
  });
}

std::vector<Var> split(const Var& x, const std::vector<int64_t>& sizes, int axis) {
  const int a = norm_axis(axis, x.value().rank(), "split");
  int64_t total = 0;
  for (auto v : sizes) total += v;
  if (total != x.shape()[a])
    throw std::invalid_argument("split: sizes sum to " + std::to_string(total) + " but axis has " +
                                std::to_string(x.shape()[a]));
  std::vector<Var> out;
  int64_t off = 0;
  for (auto v : sizes) {
    out.push_back(slice(x, a, off, v));
    off += v;
  }
  return out;
}

Var reshape(const Var& x, const Shape& shape) {
  Tensor y = x.value().reshape(shape);
  return record_op("reshape", y, {x}, [x](const Tensor& g) {
    if (x.requires_grad()) x.grad().add_(g.reshape(x.shape()));
  });
}

Var resize_nearest(const Var& x, int64_t Ho, int64_t Wo) {
  const ProfileScope prof("resize_nearest");
  check_rank(x.value(), 4, "resize_nearest");
  const int64_t N = x.dim(0), H = x.dim(1), W = x.dim(2), C = x.dim(3);
  if (Ho < 1 || Wo < 1) throw std::invalid_argument("resize_nearest: output size must be positive");
  // src = ⌊dst·in/out⌋ in exact integer arithmetic.
  auto src_of = [](int64_t d, int64_t in, int64_t out) { return d * in / out; };
  auto values = [x, N, H, W, C, Ho, Wo, src_of] {
    Tensor y = Tensor::empty({N, Ho, Wo, C}, x.dtype());
    dispatch(x.dtype(), [&](auto t) {
      using T = decltype(t);
      const T* px = x.value().data<T>();
      T* py = y.data<T>();
#pragma omp parallel for collapse(2) schedule(static)
      for (int64_t n = 0; n < N; ++n)
        for (int64_t oy = 0; oy < Ho; ++oy) {
          const int64_t iy = src_of(oy, H, Ho);
          for (int64_t ox = 0; ox < Wo; ++ox) {
            const T* s = px + ((n * H + iy) * W + src_of(ox, W, Wo)) * C;
            std::memcpy(py + ((n * Ho + oy) * Wo + ox) * C, s, sizeof(T) * C);
          }
        }
    });
    return y;
  };
  Var y = record_op("resize_nearest", values(), {x}, [x, N, H, W, C, Ho, Wo, src_of](const Tensor& g) {
    if (!x.requires_grad()) return;
    dispatch(g.dtype(), [&](auto t) {
      using T = decltype(t);
      const T* pg = g.data<T>();
      T* pd = x.grad().data<T>();
      // Each source row gathers from its own range of output rows (no two threads write one pixel).
#pragma omp parallel for collapse(2) schedule(static)
      for (int64_t n = 0; n < N; ++n)
        for (int64_t iy = 0; iy < H; ++iy) {
          for (int64_t oy = (iy * Ho + H - 1) / H; oy < Ho && src_of(oy, H, Ho) == iy; ++oy)
            for (int64_t ox = 0; ox < Wo; ++ox) {
              const T* s = pg + ((n * Ho + oy) * Wo + ox) * C;
              T* d = pd + ((n * H + iy) * W + src_of(ox, W, Wo)) * C;
              for (int64_t c = 0; c < C; ++c) d[c] += s[c];
            }
        }
    });
  });
  if (y.requires_grad())
    y.impl()->rebuild = [values] {
      const ProfileScope remake("resize_nearest.remake", ProfilePhase::Backward);
      return values();
    };
  return y;
}

}  // namespace mondi
