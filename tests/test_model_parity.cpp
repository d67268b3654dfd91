// PyTorch parity of the student and KBNet (fixture from `python3 tools/torch_models.py fixture`):
// same synthetic weights (model/synthetic_weights.h) on both sides, 1x64x96 input with 300 sparse
// points, reference intrinsics behaviour; forward depth within 1e-4 relative, gradients of mean(depth)
// w.r.t. named parameters within 1e-3 of the largest gradient entry; PoseNet (training-mode batch norm)
// pose vector, gradients and running statistics likewise.
#include <doctest/doctest.h>

#include <cmath>
#include <filesystem>

#include "engine/npy.h"
#include "engine/ops.h"
#include "model/depth_net.h"
#include "model/posenet.h"
#include "model/synthetic_weights.h"

using namespace mondi;
using namespace mondi::model;

namespace {

const std::string kDir = std::string(MONDI_SOURCE_DIR) + "/tests/fixtures/models/";

void check_model(const std::string& tag, DepthNetConfig cfg) {
  cfg.reference_intrinsics_bug = true;
  DepthNet net(cfg, 0);
  fill_synthetic_weights(net.params(), 0);
  Tensor image = load_npy(kDir + "image.npy"), sparse = load_npy(kDir + "sparse_depth.npy"),
         valid = load_npy(kDir + "validity.npy"), K = load_npy(kDir + "K.npy");
  Tensor expect = load_npy(kDir + tag + "_depth.npy");
  net.params().zero_grad();
  Var d = net.forward(constant(image), constant(sparse), constant(valid), K);
  REQUIRE(d.shape() == expect.shape());
  double max_rel = 0;
  auto a = d.value().to_vector(), b = expect.to_vector();
  for (std::size_t i = 0; i < a.size(); ++i) max_rel = std::max(max_rel, std::abs(a[i] - b[i]) / std::abs(b[i]));
  MESSAGE(tag << " forward: max relative error " << max_rel);
  CHECK(max_rel <= 1e-4);
  backward(mean(d));
  int n_grads = 0;
  for (const auto& e : std::filesystem::directory_iterator(kDir)) {
    const std::string f = e.path().filename().string(), head = tag + "_grad__";
    if (f.rfind(head, 0) != 0) continue;
    const std::string name = f.substr(head.size(), f.size() - head.size() - 4);
    Tensor g = load_npy(e.path().string());
    const Tensor& mine = net.params().get(name).grad();
    REQUIRE(mine.shape() == g.shape());
    auto x = mine.to_vector(), y = g.to_vector();
    double diff = 0, scale = 0;
    for (std::size_t i = 0; i < x.size(); ++i) diff = std::max(diff, std::abs(x[i] - y[i])), scale = std::max(scale, std::abs(y[i]));
    MESSAGE(tag << " grad " << name << ": max |diff| / max |g| = " << diff / scale << " (max |g| " << scale << ")");
    CHECK(scale > 0);
    CHECK(diff <= 1e-3 * scale);
    ++n_grads;
  }
  CHECK(n_grads >= 8);
}

}  // namespace

TEST_CASE("student matches the PyTorch definition") { check_model("student", DepthNetConfig::student(Dataset::VOID)); }
TEST_CASE("KBNet matches the PyTorch definition") { check_model("kbnet", DepthNetConfig::kbnet(Dataset::VOID)); }

TEST_CASE("the fixture is sensitive to the per-level intrinsics (correct K differs from the reference's)") {
  DepthNetConfig cfg = DepthNetConfig::student(Dataset::VOID);
  cfg.reference_intrinsics_bug = false;
  DepthNet net(cfg, 0);
  fill_synthetic_weights(net.params(), 0);
  NoGrad ng;
  Var d = net.forward(constant(load_npy(kDir + "image.npy")), constant(load_npy(kDir + "sparse_depth.npy")),
                      constant(load_npy(kDir + "validity.npy")), load_npy(kDir + "K.npy"));
  auto a = d.value().to_vector(), b = load_npy(kDir + "student_depth.npy").to_vector();
  double max_rel = 0;
  for (std::size_t i = 0; i < a.size(); ++i) max_rel = std::max(max_rel, std::abs(a[i] - b[i]) / std::abs(b[i]));
  MESSAGE("correct intrinsics vs reference: max relative difference " << max_rel);
  CHECK(max_rel > 1e-3);
}

namespace {

Tensor pose_image(int k, int N = 2, int H = 192, int W = 256) {
  Tensor t = Tensor::empty({N, H, W, 3});
  float* p = t.data<float>();
  for (int n = 0; n < N; ++n)
    for (int y = 0; y < H; ++y)
      for (int x = 0; x < W; ++x)
        for (int c = 0; c < 3; ++c) {
          const int64_t h = (((int64_t(n) * 131 + y * 17 + x * 29 + c * 71 + k * 1013) * 2654435761LL) % (1LL << 32)) >> 8;
          *p++ = float(double(h) / double(1 << 24));
        }
  return t;
}

}  // namespace

TEST_CASE("PoseNet (training-mode batch norm) matches the PyTorch definition") {
  PoseNet net({}, 0);
  fill_synthetic_weights(net.params(), 0);
  net.params().zero_grad();
  Var v = net.forward(constant(pose_image(0)), constant(pose_image(1)));
  Tensor expect = load_npy(kDir + "pose_vector.npy");
  REQUIRE(v.shape() == expect.shape());
  auto a = v.value().to_vector(), b = expect.to_vector();
  double diff = 0, scale = 0;
  for (std::size_t i = 0; i < a.size(); ++i) diff = std::max(diff, std::abs(a[i] - b[i])), scale = std::max(scale, std::abs(b[i]));
  MESSAGE("pose vector: max |diff| / max |v| = " << diff / scale);
  CHECK(diff <= 1e-4 * scale);
  Tensor c = Tensor::from({1, 6}, std::vector<float>{1, -2, 3, 0.5f, -1.5f, 2.5f});
  backward(sum(mul(v, constant(c))));
  for (const char* name : {"encoder.conv1.conv.weight", "encoder.conv1.batch_norm.weight", "encoder.blocks3.0.projection.conv.weight",
                           "encoder.blocks5.1.conv2.batch_norm.bias", "decoder.conv.2.conv.weight"}) {
    Tensor g = load_npy(kDir + "pose_grad__" + name + ".npy");
    const Tensor& mine = net.params().get(name).grad();
    REQUIRE(mine.shape() == g.shape());
    auto x = mine.to_vector(), y = g.to_vector();
    double d = 0, s = 0;
    for (std::size_t i = 0; i < x.size(); ++i) d = std::max(d, std::abs(x[i] - y[i])), s = std::max(s, std::abs(y[i]));
    MESSAGE("pose grad " << std::string(name) << ": max |diff| / max |g| = " << d / s);
    CHECK(s > 0);
    CHECK(d <= 1e-3 * s);
  }
  for (const char* name : {"encoder.conv1.batch_norm.running_mean", "encoder.blocks4.1.conv1.batch_norm.running_var"}) {
    auto x = net.params().get(name).value().to_vector(), y = load_npy(kDir + "pose_buffer__" + name + ".npy").to_vector();
    double d = 0, s = 0;
    for (std::size_t i = 0; i < x.size(); ++i) d = std::max(d, std::abs(x[i] - y[i])), s = std::max(s, std::abs(y[i]));
    MESSAGE("pose buffer " << std::string(name) << ": max |diff| / max = " << d / s);
    CHECK(d <= 1e-4 * s);
  }
}
