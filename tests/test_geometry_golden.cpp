// Geometry kernels and ops against PyTorch golden fixtures (tools/golden_geometry.py, float64 torch 1.13):
// grid_sample(align_corners=True, border / zeros) forward and both gradients, the reference's
// reprojection with a Rodrigues pose and its gradients, and the full warp chain.
#include <doctest/doctest.h>

#include <cmath>
#include <string>

#include "engine/npy.h"
#include "engine/ops_geometry.h"
#include "kernels/grid_sample.h"
#include "kernels/reproject.h"

using namespace mondi;

namespace {

Tensor fixture(const std::string& name) {
  return load_npy(std::string(MONDI_SOURCE_DIR) + "/tests/fixtures/geometry/" + name + ".npy", DType::F64);
}

double max_abs_diff(const Tensor& a, const Tensor& b) {
  REQUIRE(a.numel() == b.numel());
  auto x = a.to_vector(), y = b.to_vector();
  double m = 0;
  for (size_t i = 0; i < x.size(); ++i) m = std::max(m, std::fabs(x[i] - y[i]));
  return m;
}

}  // namespace

TEST_CASE("grid sample matches torch.nn.functional.grid_sample (align_corners=True)") {
  for (auto [name, pad] : {std::pair{"border", kernels::Padding::Border}, std::pair{"zeros", kernels::Padding::Zeros}}) {
    CAPTURE(name);
    const std::string p = std::string("grid_") + name + "_";
    Tensor img = fixture(p + "image"), xy = fixture(p + "coords"), go = fixture(p + "dout");
    Tensor out_t = fixture(p + "out"), di_t = fixture(p + "dimage"), dc_t = fixture(p + "dcoords");
    kernels::SampleGeom g{int(img.dim(0)), int(img.dim(1)), int(img.dim(2)), int(img.dim(3)),
                          int(xy.dim(1)), int(xy.dim(2)), pad};
    Tensor out = Tensor::empty(out_t.shape(), DType::F64), di = Tensor::zeros(img.shape(), DType::F64),
           dc = Tensor::zeros(xy.shape(), DType::F64);
    kernels::grid_sample_ref(g, img.data<double>(), xy.data<double>(), out.data<double>());
    kernels::grid_sample_backward_ref(g, img.data<double>(), xy.data<double>(), go.data<double>(), di.data<double>(),
                                      dc.data<double>());
    CHECK(max_abs_diff(out, out_t) <= 1e-12);
    CHECK(max_abs_diff(di, di_t) <= 1e-12);
    CHECK(max_abs_diff(dc, dc_t) <= 1e-10);

    Tensor imgf = img.to(DType::F32), xyf = xy.to(DType::F32), gof = go.to(DType::F32);
    Tensor outf = Tensor::empty(out_t.shape()), dif = Tensor::zeros(img.shape()), dcf = Tensor::zeros(xy.shape());
    kernels::grid_sample(g, imgf.data<float>(), xyf.data<float>(), outf.data<float>());
    kernels::grid_sample_backward(g, imgf.data<float>(), xyf.data<float>(), gof.data<float>(), dif.data<float>(),
                                  dcf.data<float>());
    CHECK(max_abs_diff(outf, out_t) <= 1e-5);
    CHECK(max_abs_diff(dif, di_t) <= 1e-5);
    CHECK(max_abs_diff(dcf, dc_t) <= 1e-4);
  }
}

TEST_CASE("reprojection with a Rodrigues pose matches the reference's PyTorch code") {
  Tensor depth = fixture("reproj_depth"), K = fixture("reproj_K"), v = fixture("reproj_pose6");
  Tensor T_t = fixture("reproj_pose44"), e = fixture("reproj_dcoords"), xy_t = fixture("reproj_coords");
  Tensor dd_t = fixture("reproj_ddepth"), dv_t = fixture("reproj_dpose6");
  const int N = int(depth.dim(0)), H = int(depth.dim(1)), W = int(depth.dim(2));

  Tensor T = Tensor::empty({N, 4, 4}, DType::F64);
  kernels::pose_from_axis_angle(N, v.data<double>(), T.data<double>());
  CHECK(max_abs_diff(T, T_t) <= 1e-15);

  Tensor xy = Tensor::empty(xy_t.shape(), DType::F64), dd = Tensor::zeros(depth.shape(), DType::F64);
  Tensor dT = Tensor::zeros({N, 4, 4}, DType::F64), dv = Tensor::zeros(v.shape(), DType::F64);
  kernels::reproject_ref(N, H, W, depth.data<double>(), K.data<double>(), T.data<double>(), xy.data<double>());
  kernels::reproject_backward_ref(N, H, W, depth.data<double>(), K.data<double>(), T.data<double>(), e.data<double>(),
                                  dd.data<double>(), dT.data<double>());
  kernels::pose_from_axis_angle_backward(N, v.data<double>(), dT.data<double>(), dv.data<double>());
  CHECK(max_abs_diff(xy, xy_t) <= 1e-11);
  CHECK(max_abs_diff(dd, dd_t) <= 1e-11);
  CHECK(max_abs_diff(dv, dv_t) <= 1e-9);

  Tensor depthf = depth.to(DType::F32), Kf = K.to(DType::F32), Tf = T.to(DType::F32), ef = e.to(DType::F32);
  Tensor xyf = Tensor::empty(xy_t.shape()), ddf = Tensor::zeros(depth.shape()), dTf = Tensor::zeros({N, 4, 4});
  kernels::reproject(N, H, W, depthf.data<float>(), Kf.data<float>(), Tf.data<float>(), xyf.data<float>());
  kernels::reproject_backward(N, H, W, depthf.data<float>(), Kf.data<float>(), Tf.data<float>(), ef.data<float>(),
                              ddf.data<float>(), dTf.data<float>());
  CHECK(max_abs_diff(xyf, xy_t) <= 1e-4);
  CHECK(max_abs_diff(ddf, dd_t) <= 1e-4);
  CHECK(max_abs_diff(dTf, dT) <= 1e-3);
}

TEST_CASE("warp chain through the ops (depth, pose vector -> warped image) matches PyTorch") {
  Tensor depth = fixture("reproj_depth"), K = fixture("reproj_K"), v = fixture("reproj_pose6");
  Tensor img = fixture("chain_image"), go = fixture("chain_dout"), out_t = fixture("chain_out");
  Tensor dd_t = fixture("chain_ddepth"), dv_t = fixture("chain_dpose6");
  for (DType dt : {DType::F64, DType::F32}) {
    CAPTURE(dtype_name(dt));
    const bool f64 = dt == DType::F64;
    Var d(depth.to(dt), true), p(v.to(dt), true);
    Var out = grid_sample(constant(img.to(dt)), reproject_coords(d, K, pose_from_axis_angle(p)));
    backward(out, go.to(dt));
    CHECK(max_abs_diff(out.value(), out_t) <= (f64 ? 1e-12 : 1e-5));
    CHECK(max_abs_diff(d.grad(), dd_t) <= (f64 ? 1e-11 : 1e-4));
    CHECK(max_abs_diff(p.grad(), dv_t) <= (f64 ? 1e-9 : 2e-3));
  }
}
