#include "engine/ops_photometric.h"

#include <stdexcept>
#include <string>

#include "engine/dispatch.h"
#include "engine/op_profile.h"
#include "kernels/photometric.h"

namespace mondi {

namespace {

struct Nhwc {
  int N, H, W, C;
};

Nhwc image_dims(const Tensor& t, const char* what) {
  check_rank(t, 4, what);
  return {int(t.dim(0)), int(t.dim(1)), int(t.dim(2)), int(t.dim(3))};
}

// A constant map that must match `like` in shape [N][H][W][1] and dtype.
void check_map(const Tensor& t, const Shape& shape, DType dt, const char* what) {
  check_shape(t, shape, what);
  check_dtype(t, dt, what);
}

template <class T> T* grad_or_null(const Var& v) { return v.requires_grad() ? v.grad().data<T>() : nullptr; }

}  // namespace

// s = Σ_ch score(SSIM(a, b));  da, db from the fused transpose-box backward (kernels/ssim.h).
Var ssim_residual(const Var& a, const Var& b, kernels::SsimScore mode) {
  const ProfileScope prof("ssim_residual");
  const Nhwc d = image_dims(a.value(), "ssim_residual image a (NHWC)");
  check_same_shape(b.value(), a.value(), "ssim_residual image b");
  check_dtype(b.value(), a.dtype(), "ssim_residual image b");
  Tensor s = Tensor::empty({d.N, d.H, d.W, 1}, a.dtype());
  run_kernel(a.dtype(), [&](auto t, auto fast) {
    using T = decltype(t);
    const T *pa = a.value().data<T>(), *pb = b.value().data<T>();
    if constexpr (fast) kernels::ssim_residual_forward(d.N, d.H, d.W, d.C, pa, pb, s.data<T>(), mode);
    else kernels::ssim_residual_forward_ref(d.N, d.H, d.W, d.C, pa, pb, s.data<T>(), mode);
  });
  return record_op("ssim_residual", s, {a, b}, [a, b, d, mode](const Tensor& gs) {
    run_kernel(gs.dtype(), [&](auto t, auto fast) {
      using T = decltype(t);
      const T *pa = a.value().data<T>(), *pb = b.value().data<T>(), *g = gs.data<T>();
      T *ga = grad_or_null<T>(a), *gb = grad_or_null<T>(b);
      if constexpr (fast) kernels::ssim_residual_backward(d.N, d.H, d.W, d.C, pa, pb, g, ga, gb, mode);
      else kernels::ssim_residual_backward_ref(d.N, d.H, d.W, d.C, pa, pb, g, ga, gb, mode);
    });
  });
}

// c = Σ_ch |a − b|;  da += gc·sign(a − b), db −= gc·sign(a − b).
Var color_l1(const Var& a, const Var& b) {
  const ProfileScope prof("color_l1");
  const Nhwc d = image_dims(a.value(), "color_l1 image a (NHWC)");
  check_same_shape(b.value(), a.value(), "color_l1 image b");
  check_dtype(b.value(), a.dtype(), "color_l1 image b");
  const int64_t P = int64_t(d.N) * d.H * d.W;
  Tensor c = Tensor::empty({d.N, d.H, d.W, 1}, a.dtype());
  run_kernel(a.dtype(), [&](auto t, auto fast) {
    using T = decltype(t);
    const T *pa = a.value().data<T>(), *pb = b.value().data<T>();
    if constexpr (fast) kernels::color_l1_forward(P, d.C, pa, pb, c.data<T>());
    else kernels::color_l1_forward_ref(P, d.C, pa, pb, c.data<T>());
  });
  return record_op("color_l1", c, {a, b}, [a, b, P, d](const Tensor& gc) {
    run_kernel(gc.dtype(), [&](auto t, auto fast) {
      using T = decltype(t);
      const T *pa = a.value().data<T>(), *pb = b.value().data<T>(), *g = gc.data<T>();
      if constexpr (fast) kernels::color_l1_backward(P, d.C, pa, pb, g, grad_or_null<T>(a), grad_or_null<T>(b));
      else kernels::color_l1_backward_ref(P, d.C, pa, pb, g, grad_or_null<T>(a), grad_or_null<T>(b));
    });
  });
}

// ℓ_sm = mean(λx|∂x d|) + mean(λy|∂y d|)  (kernels/photometric.h).
Var smoothness_loss(const Var& depth, const Tensor& image, const Tensor& weight) {
  const ProfileScope prof("smoothness_loss");
  const Nhwc d = image_dims(depth.value(), "smoothness_loss depth (NHWC)");
  if (d.C != 1) throw std::invalid_argument("smoothness_loss: depth must have 1 channel, got " + shape_str(depth.shape()));
  const Nhwc im = image_dims(image, "smoothness_loss image (NHWC)");
  if (im.N != d.N || im.H != d.H || im.W != d.W)
    throw std::invalid_argument("smoothness_loss: image " + shape_str(image.shape()) + " does not match depth " +
                                shape_str(depth.shape()));
  check_dtype(image, depth.dtype(), "smoothness_loss image");
  if (weight.defined()) check_map(weight, depth.shape(), depth.dtype(), "smoothness_loss weight");
  Tensor loss = Tensor::empty({1}, depth.dtype());
  run_kernel(depth.dtype(), [&](auto t, auto fast) {
    using T = decltype(t);
    const T *pd = depth.value().data<T>(), *pi = image.data<T>(), *pw = weight.defined() ? weight.data<T>() : nullptr;
    if constexpr (fast) loss.data<T>()[0] = T(kernels::smoothness_forward(d.N, d.H, d.W, im.C, pd, pi, pw));
    else loss.data<T>()[0] = T(kernels::smoothness_forward_ref(d.N, d.H, d.W, im.C, pd, pi, pw));
  });
  return record_op("smoothness_loss", loss, {depth}, [depth, image, weight, d, im](const Tensor& g) {
    if (!depth.requires_grad()) return;
    run_kernel(g.dtype(), [&](auto t, auto fast) {
      using T = decltype(t);
      const T *pd = depth.value().data<T>(), *pi = image.data<T>(), *pw = weight.defined() ? weight.data<T>() : nullptr;
      const double gl = double(g.data<T>()[0]);
      if constexpr (fast) kernels::smoothness_backward(d.N, d.H, d.W, im.C, pd, pi, pw, gl, depth.grad().data<T>());
      else kernels::smoothness_backward_ref(d.N, d.H, d.W, im.C, pd, pi, pw, gl, depth.grad().data<T>());
    });
  });
}

// ℓ_sz = mean_n [Σ v|d − z| / Σ v]  (kernels/photometric.h).
Var sparse_l1_loss(const Var& depth, const Tensor& z, const Tensor& v) {
  const ProfileScope prof("sparse_l1_loss");
  const Nhwc d = image_dims(depth.value(), "sparse_l1_loss depth (NHWC)");
  if (d.C != 1) throw std::invalid_argument("sparse_l1_loss: depth must have 1 channel, got " + shape_str(depth.shape()));
  check_map(z, depth.shape(), depth.dtype(), "sparse_l1_loss sparse depth");
  check_map(v, depth.shape(), depth.dtype(), "sparse_l1_loss validity");
  const int64_t HW = int64_t(d.H) * d.W;
  Tensor loss = Tensor::empty({1}, depth.dtype());
  run_kernel(depth.dtype(), [&](auto t, auto fast) {
    using T = decltype(t);
    const T *pd = depth.value().data<T>(), *pz = z.data<T>(), *pv = v.data<T>();
    if constexpr (fast) loss.data<T>()[0] = T(kernels::sparse_l1_forward(d.N, HW, pd, pz, pv));
    else loss.data<T>()[0] = T(kernels::sparse_l1_forward_ref(d.N, HW, pd, pz, pv));
  });
  return record_op("sparse_l1_loss", loss, {depth}, [depth, z, v, d, HW](const Tensor& g) {
    if (!depth.requires_grad()) return;
    run_kernel(g.dtype(), [&](auto t, auto fast) {
      using T = decltype(t);
      const T *pd = depth.value().data<T>(), *pz = z.data<T>(), *pv = v.data<T>();
      const double gl = double(g.data<T>()[0]);
      if constexpr (fast) kernels::sparse_l1_backward(d.N, HW, pd, pz, pv, gl, depth.grad().data<T>());
      else kernels::sparse_l1_backward_ref(d.N, HW, pd, pz, pv, gl, depth.grad().data<T>());
    });
  });
}

}  // namespace mondi
