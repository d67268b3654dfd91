#include "engine/ops_geometry.h"

#include <stdexcept>
#include <type_traits>
#include <string>

#include "engine/dispatch.h"
#include "engine/op_profile.h"
#include "kernels/backproject.h"
#include "kernels/reproject.h"

namespace mondi {

namespace {

int batch_of(const Var& x, const char* what) {
  if (x.value().rank() < 1) throw std::invalid_argument(std::string(what) + ": expected a batched tensor");
  return int(x.dim(0));
}

// K as [N][3][3] in dtype `dt` (accepts any shape with 9·N elements).
Tensor intrinsics_as(const Tensor& K, int N, DType dt, const char* what) {
  if (!K.defined() || K.numel() != 9 * int64_t(N))
    throw std::invalid_argument(std::string(what) + ": intrinsics K must hold " + std::to_string(N) +
                                " 3x3 matrices, got shape " + (K.defined() ? shape_str(K.shape()) : "undefined"));
  return K.to(dt).reshape({N, 3, 3});
}

void check_depth(const Var& d, const char* what) {
  check_rank(d.value(), 4, what);
  if (d.dim(3) != 1)
    throw std::invalid_argument(std::string(what) + ": depth must be [N][H][W][1], got " + shape_str(d.shape()));
}

}  // namespace

Var pose_from_axis_angle(const Var& v) {
  const ProfileScope prof("pose_from_axis_angle");
  if (v.value().rank() < 1 || v.dim(-1) != 6 || v.numel() % 6 != 0)
    throw std::invalid_argument("pose_from_axis_angle: expected [N][6] (axis-angle, translation), got " +
                                shape_str(v.shape()));
  const int N = int(v.numel() / 6);
  Tensor T = Tensor::empty({N, 4, 4}, v.dtype());
  dispatch(v.dtype(), [&](auto t) {
    using S = decltype(t);
    kernels::pose_from_axis_angle(N, v.value().data<S>(), T.data<S>());
  });
  return record_op("pose_from_axis_angle", T, {v}, [v, N](const Tensor& gT) {
    if (!v.requires_grad()) return;
    dispatch(gT.dtype(), [&](auto t) {
      using S = decltype(t);
      kernels::pose_from_axis_angle_backward(N, v.value().data<S>(), gT.data<S>(), v.grad().data<S>());
    });
  });
}

Var reproject_coords(const Var& depth, const Tensor& K, const Var& pose) {
  const ProfileScope prof("reproject_coords");
  check_depth(depth, "reproject_coords");
  const int N = batch_of(depth, "reproject_coords"), H = int(depth.dim(1)), W = int(depth.dim(2));
  check_shape(pose.value(), {N, 4, 4}, "reproject_coords pose");
  check_dtype(pose.value(), depth.dtype(), "reproject_coords pose");
  Tensor Kt = intrinsics_as(K, N, depth.dtype(), "reproject_coords");
  Tensor xy = Tensor::empty({N, H, W, 2}, depth.dtype());
  run_kernel(depth.dtype(), [&](auto t, auto fast) {
    using S = decltype(t);
    const S *d = depth.value().data<S>(), *k = Kt.data<S>(), *p = pose.value().data<S>();
    if constexpr (fast) kernels::reproject(N, H, W, d, k, p, xy.data<S>());
    else kernels::reproject_ref(N, H, W, d, k, p, xy.data<S>());
  });
  return record_op("reproject_coords", xy, {depth, pose}, [depth, pose, Kt, N, H, W](const Tensor& g) {
    if (!depth.requires_grad() && !pose.requires_grad()) return;
    run_kernel(g.dtype(), [&](auto t, auto fast) {
      using S = decltype(t);
      const S *d = depth.value().data<S>(), *k = Kt.data<S>(), *p = pose.value().data<S>();
      S* gd = depth.requires_grad() ? depth.grad().data<S>() : nullptr;
      S* gp = pose.requires_grad() ? pose.grad().data<S>() : nullptr;
      if constexpr (fast) kernels::reproject_backward(N, H, W, d, k, p, g.data<S>(), gd, gp);
      else kernels::reproject_backward_ref(N, H, W, d, k, p, g.data<S>(), gd, gp);
    });
  });
}

Var stereo_coords(const Var& depth, const Tensor& fb) {
  const ProfileScope prof("stereo_coords");
  check_depth(depth, "stereo_coords");
  const int N = batch_of(depth, "stereo_coords"), H = int(depth.dim(1)), W = int(depth.dim(2));
  if (!fb.defined() || fb.numel() != N)
    throw std::invalid_argument("stereo_coords: focal-baseline must hold one value per sample (" + std::to_string(N) +
                                "), got " + (fb.defined() ? shape_str(fb.shape()) : "undefined"));
  Tensor f = fb.to(depth.dtype());
  Tensor xy = Tensor::empty({N, H, W, 2}, depth.dtype());
  run_kernel(depth.dtype(), [&](auto t, auto fast) {
    using S = decltype(t);
    if constexpr (fast) kernels::stereo_coords(N, H, W, depth.value().data<S>(), f.data<S>(), xy.data<S>());
    else kernels::stereo_coords_ref(N, H, W, depth.value().data<S>(), f.data<S>(), xy.data<S>());
  });
  return record_op("stereo_coords", xy, {depth}, [depth, f, N, H, W](const Tensor& g) {
    if (!depth.requires_grad()) return;
    run_kernel(g.dtype(), [&](auto t, auto fast) {
      using S = decltype(t);
      const S *d = depth.value().data<S>(), *fp = f.data<S>();
      if constexpr (fast)
        kernels::stereo_coords_backward(N, H, W, d, fp, g.data<S>(), depth.grad().data<S>());
      else kernels::stereo_coords_backward_ref(N, H, W, d, fp, g.data<S>(), depth.grad().data<S>());
    });
  });
}

namespace {

kernels::SampleGeom sample_geom(const Tensor& image, const Tensor& coords, kernels::Padding padding, const char* what) {
  check_rank(image, 4, what);
  check_rank(coords, 4, what);
  if (coords.dim(0) != image.dim(0) || coords.dim(3) != 2)
    throw std::invalid_argument(std::string(what) + ": coords must be [N][Ho][Wo][2] with N of the image " +
                                shape_str(image.shape()) + ", got " + shape_str(coords.shape()));
  check_dtype(coords, image.dtype(), what);
  kernels::SampleGeom g{int(image.dim(0)), int(image.dim(1)), int(image.dim(2)), int(image.dim(3)),
                        int(coords.dim(1)), int(coords.dim(2)), padding};
  kernels::check_sample_geom(g, what);
  return g;
}

}  // namespace

Var grid_sample(const Var& image, const Var& coords, kernels::Padding padding) {
  const ProfileScope prof("grid_sample");
  const kernels::SampleGeom g = sample_geom(image.value(), coords.value(), padding, "grid_sample");
  Tensor out = Tensor::empty({g.N, g.Ho, g.Wo, g.C}, image.dtype());
  run_kernel(image.dtype(), [&](auto t, auto fast) {
    using S = decltype(t);
    const S *im = image.value().data<S>(), *xy = coords.value().data<S>();
    if constexpr (fast) kernels::grid_sample(g, im, xy, out.data<S>());
    else kernels::grid_sample_ref(g, im, xy, out.data<S>());
  });
  return record_op("grid_sample", out, {image, coords}, [image, coords, g](const Tensor& go) {
    if (!image.requires_grad() && !coords.requires_grad()) return;
    run_kernel(go.dtype(), [&](auto t, auto fast) {
      using S = decltype(t);
      const S *im = image.value().data<S>(), *xy = coords.value().data<S>();
      S* gi = image.requires_grad() ? image.grad().data<S>() : nullptr;
      S* gc = coords.requires_grad() ? coords.grad().data<S>() : nullptr;
      if constexpr (fast) kernels::grid_sample_backward(g, im, xy, go.data<S>(), gi, gc);
      else kernels::grid_sample_backward_ref(g, im, xy, go.data<S>(), gi, gc);
    });
  });
}

Tensor sample_validity(const Tensor& coords, int H, int W) {
  check_rank(coords, 4, "sample_validity");
  if (coords.dim(3) != 2) throw std::invalid_argument("sample_validity: coords must be [N][Ho][Wo][2], got " + shape_str(coords.shape()));
  Tensor v = Tensor::empty({coords.dim(0), coords.dim(1), coords.dim(2), 1}, coords.dtype());
  dispatch(coords.dtype(), [&](auto t) {
    using S = decltype(t);
    const S* xy = coords.data<S>();
    S* o = v.data<S>();
    for (int64_t p = 0; p < v.numel(); ++p)
      o[p] = S(xy[2 * p] >= S(0) && xy[2 * p] <= S(W - 1) && xy[2 * p + 1] >= S(0) && xy[2 * p + 1] <= S(H - 1));
  });
  return v;
}

Var backproject(const Var& z, const Tensor& K) {
  const ProfileScope prof("backproject");
  check_depth(z, "backproject");
  const int N = batch_of(z, "backproject"), h = int(z.dim(1)), w = int(z.dim(2));
  Tensor Kt = intrinsics_as(K, N, z.dtype(), "backproject");
  Tensor xyz = Tensor::empty({N, h, w, 3}, z.dtype());
  run_kernel(z.dtype(), [&](auto t, auto fast) {
    using S = decltype(t);
    if constexpr (fast) kernels::backproject(N, h, w, Kt.data<S>(), z.value().data<S>(), xyz.data<S>());
    else kernels::backproject_ref(N, h, w, Kt.data<S>(), z.value().data<S>(), xyz.data<S>());
  });
  return record_op("backproject", xyz, {z}, [z, Kt, N, h, w](const Tensor& g) {
    if (!z.requires_grad()) return;
    run_kernel(g.dtype(), [&](auto t, auto fast) {
      using S = decltype(t);
      if constexpr (fast)
        kernels::backproject_backward(N, h, w, Kt.data<S>(), g.data<S>(), z.grad().data<S>());
      else kernels::backproject_backward_ref(N, h, w, Kt.data<S>(), g.data<S>(), z.grad().data<S>());
    });
  });
}

Tensor camera_coords(const Tensor& K, int N, int h, int w) {
  Tensor Kt = intrinsics_as(K, N, K.dtype(), "camera_coords");
  if (h <= 0 || w <= 0) throw std::invalid_argument("camera_coords: sizes must be positive");
  Tensor X = Tensor::empty({N, h, w, 3}, K.dtype());
  run_kernel(K.dtype(), [&](auto t, auto fast) {
    using S = decltype(t);
    if constexpr (fast) kernels::camera_coords(N, h, w, Kt.data<S>(), X.data<S>());
    else kernels::camera_coords_ref(N, h, w, Kt.data<S>(), X.data<S>());
  });
  return X;
}

Tensor intrinsics_for_level(const Tensor& K, int level, int H, int W, int h_l, int w_l, int h_1, int w_1,
                            bool reference_bug) {
  const auto s = kernels::intrinsics_scale(level, H, W, h_l, w_l, h_1, w_1, reference_bug);
  if (!K.defined() || K.numel() % 9 != 0)
    throw std::invalid_argument("intrinsics_for_level: K must be [N][3][3]");
  const int N = int(K.numel() / 9);
  Tensor out = Tensor::empty(K.shape(), K.dtype());
  dispatch(K.dtype(), [&](auto t) {
    using S = decltype(t);
    kernels::scale_intrinsics(N, K.data<S>(), s, out.data<S>());
  });
  return out;
}

}  // namespace mondi
