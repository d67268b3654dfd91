// Fast convolution kernels against PyTorch golden tensors (the kGolden cases of tests/cases/conv_cases.h,
// written by tools/golden_conv.py into tests/fixtures/conv/):
// forward y, input gradient gx and weight gradient gw of loss = Σ gy·y, in NHWC / HWIO layout.
#include <doctest/doctest.h>

#include <cmath>
#include <string>
#include <vector>

#include "engine/npy.h"
#include "kernels/conv2d.h"
#include "tests/cases/conv_cases.h"

using namespace mondi;
using namespace mondi::kernels;

namespace {

const std::string kDir = std::string(MONDI_SOURCE_DIR) + "/tests/fixtures/conv/";

Tensor load(const std::string& name, const char* what, int64_t expect) {
  Tensor t = load_npy(kDir + name + "_" + what + ".npy");
  REQUIRE_MESSAGE(t.numel() == expect, name << "_" << what << ": expected " << expect << " elements");
  return t;
}

// Largest |a − b| / (1e-3 + max |b|) over the tensor: error relative to the tensor's scale.
double rel_err(const float* a, const Tensor& b) {
  const float* bp = b.data<float>();
  double worst = 0, scale = 0;
  for (int64_t i = 0; i < b.numel(); ++i) scale = std::max(scale, std::abs(double(bp[i])));
  for (int64_t i = 0; i < b.numel(); ++i) worst = std::max(worst, std::abs(double(a[i]) - bp[i]));
  return worst / (1e-3 + scale);
}

}  // namespace

TEST_CASE("conv2d kernels match PyTorch golden tensors") {
  int cases = 0;
  for (const cases::ConvCase& c : cases::conv_cases(cases::kGolden)) {
    const std::string name = c.name;
    const ConvGeom g = cases::geom_of(c);
    g.validate();
    INFO(name << ": " << g.str());
    const Tensor x = load(name, "x", g.x_size()), w = load(name, "w", g.w_size());
    const Tensor gy = load(name, "gy", g.y_size()), y = load(name, "y", g.y_size());
    const Tensor gx = load(name, "gx", g.x_size()), gw = load(name, "gw", g.w_size());
    std::vector<float> yo(g.y_size()), gxo(g.x_size(), 0.f), gwo(g.w_size(), 0.f);
    conv2d_forward(g, x.data<float>(), w.data<float>(), yo.data());
    conv2d_backward_data(g, gy.data<float>(), w.data<float>(), gxo.data());
    conv2d_backward_weights(g, x.data<float>(), gy.data<float>(), gwo.data());
    CHECK(rel_err(yo.data(), y) < 1e-5);
    CHECK(rel_err(gxo.data(), gx) < 1e-5);
    CHECK(rel_err(gwo.data(), gw) < 1e-5);
    ++cases;
  }
  CHECK(cases == 6);
}
