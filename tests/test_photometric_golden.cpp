// PyTorch cross-checks (fixtures written by tools/golden_photometric.py, torch 1.13): the reference's SSIM
// term (ReflectionPad2d(1), AvgPool2d(3,1), clamp, channel sum) with its gradients w.r.t. both images,
// and the S2D min/max pools (−999 trick on max_pool2d) for windows 5/15/29 with the gradient routing of
// ties. All fixtures are NHWC.
#include <doctest/doctest.h>

#include <cmath>
#include <string>
#include <vector>

#include "engine/npy.h"
#include "kernels/pool.h"
#include "kernels/ssim.h"
#include "tests/cases/pool_cases.h"

using namespace mondi;
using namespace mondi::kernels;

namespace {

Tensor fixture(const std::string& name, DType dt) {
  return load_npy(std::string(MONDI_SOURCE_DIR) + "/tests/fixtures/photometric/" + name + ".npy", dt);
}

template <class T> double max_abs_diff(const T* a, const Tensor& b) {
  const auto v = b.to_vector();
  double m = 0;
  for (size_t i = 0; i < v.size(); ++i) m = std::max(m, std::fabs(double(a[i]) - v[i]));
  return m;
}

}  // namespace

TEST_CASE("ssim residual and both gradients match PyTorch") {
  Tensor x = fixture("ssim_x", DType::F64), y = fixture("ssim_y", DType::F64);
  Tensor s = fixture("ssim_s", DType::F64), r = fixture("ssim_r", DType::F64);
  Tensor dx = fixture("ssim_dx", DType::F64), dy = fixture("ssim_dy", DType::F64);
  REQUIRE(x.rank() == 4);
  const int N = int(x.dim(0)), H = int(x.dim(1)), W = int(x.dim(2)), C = int(x.dim(3));
  check_shape(s, {N, H, W, 1}, "ssim_s fixture");
  const int64_t E = x.numel(), P = s.numel();

  // float64 reference kernel: agreement to rounding.
  std::vector<double> sr(P), gx(E, 0), gy(E, 0);
  ssim_residual_forward_ref(N, H, W, C, x.data<double>(), y.data<double>(), sr.data());
  ssim_residual_backward_ref(N, H, W, C, x.data<double>(), y.data<double>(), r.data<double>(), gx.data(), gy.data());
  CHECK(max_abs_diff(sr.data(), s) < 1e-12);
  CHECK(max_abs_diff(gx.data(), dx) < 1e-9);
  CHECK(max_abs_diff(gy.data(), dy) < 1e-9);

  // float32 fast kernels.
  Tensor xf = x.to(DType::F32), yf = y.to(DType::F32), rf = r.to(DType::F32);
  std::vector<float> sf(P), fx(E, 0), fy(E, 0);
  ssim_residual_forward(N, H, W, C, xf.data<float>(), yf.data<float>(), sf.data());
  ssim_residual_backward(N, H, W, C, xf.data<float>(), yf.data<float>(), rf.data<float>(), fx.data(), fy.data());
  double gscale = 0;
  for (double v : dx.to_vector()) gscale = std::max(gscale, std::fabs(v));
  CHECK(max_abs_diff(sf.data(), s) < 2e-5);
  CHECK(max_abs_diff(fx.data(), dx) < 1e-4 * gscale);
  CHECK(max_abs_diff(fy.data(), dy) < 1e-4 * gscale);
}

TEST_CASE("S2D min/max pools (kPoolGoldenWindows) and their gradient routing match PyTorch exactly") {
  Tensor z = fixture("pool_z", DType::F32), r = fixture("pool_r", DType::F32);
  const int N = int(z.dim(0)), H = int(z.dim(1)), W = int(z.dim(2)), C = int(z.dim(3));
  const int64_t E = z.numel();
  for (int k : cases::kPoolGoldenWindows)
    for (PoolKind kind : {PoolKind::MinNonZero, PoolKind::Max}) {
      const std::string name = std::string(kind == PoolKind::Max ? "pool_max" : "pool_min") + std::to_string(k);
      CAPTURE(name);
      Tensor want = fixture(name, DType::F32), want_dz = fixture(name + "_dz", DType::F32);
      std::vector<float> y(E), dz(E, 0.0f);
      std::vector<int32_t> arg(E);
      pool2d_forward(kind, N, H, W, C, k, z.data<float>(), y.data(), arg.data());
      CHECK(max_abs_diff(y.data(), want) == 0.0);
      pool2d_backward(N, H, W, C, k, arg.data(), r.data<float>(), dz.data());
      CHECK(max_abs_diff(dz.data(), want_dz) < 1e-5);
    }
}
