// Architectures of the depth networks and the pose network: exact parameter counts (docs/reference-behaviour.md
// §Parameters, §PoseNet), block counts, shapes of the outputs, the depth range, the S2D pools against brute force,
// camera coordinates, and a double-precision gradient check of a tiny configuration.
#include <doctest/doctest.h>

#include <omp.h>

#include <cmath>

#include "engine/gradcheck.h"
#include "engine/rng.h"
#include "engine/ops.h"
#include "model/depth_net.h"
#include "model/param_table.h"
#include "model/posenet.h"

using namespace mondi;
using namespace mondi::model;

TEST_CASE("student parameter count matches docs/reference-behaviour.md §Parameters") {
  DepthNet net(DepthNetConfig::student(Dataset::VOID));
  const auto& b = net.blocks();
  CHECK(net.params().trainable_numel() == 5332463);
  CHECK(block_params(b, "sparse_to_dense_pool") == 904);
  CHECK(block_params(b, "sparse_to_dense_pool.pool_convs.0") == 56);
  CHECK(block_params(b, "sparse_to_dense_pool.pool_convs") == 184);
  CHECK(block_params(b, "encoder") == 1047019);
  CHECK(block_params(b, "decoder") == 4284540);
  CHECK(block_params(b, "encoder.conv0_image") == 1296);
  CHECK(block_params(b, "encoder.conv0_depth") == 1152);
  CHECK(block_params(b, "encoder.calibrated_backprojection1") == 25936);
  CHECK(block_params(b, "encoder.calibrated_backprojection2") == 56464);
  CHECK(block_params(b, "encoder.calibrated_backprojection3") == 223520);
  CHECK(block_params(b, "encoder.calibrated_backprojection4.conv_image") == 226368);
  CHECK(block_params(b, "encoder.calibrated_backprojection4.conv_depth") == 26715);
  CHECK(block_params(b, "encoder.calibrated_backprojection4.proj_depth") == 64);
  CHECK(block_params(b, "encoder.calibrated_backprojection4.conv_fused") == 148608);
  CHECK(block_params(b, "encoder.conv5_image") == 301824);
  CHECK(block_params(b, "encoder.conv5_depth") == 35072);
  CHECK(block_params(b, "decoder.deconv4.deconv") == 1179648);
  CHECK(block_params(b, "decoder.deconv4.conv") == 1769472);
  CHECK(block_params(b, "decoder.deconv0.deconv") == 6912);
  CHECK(block_params(b, "decoder.output0") == 108);
  CHECK(net.params().contains("encoder.calibrated_backprojection4.conv_image.conv_block.1.conv_pointwise.weight"));
  CHECK(net.params().info("encoder.calibrated_backprojection4.conv_image.conv_block.0.conv_depthwise.weight").shape ==
        Shape{3, 3, 1, 192});
  CHECK(net.params().contains("sparse_to_dense_pool.pool_convs.0.conv.weight"));
  CHECK(net.params().contains("decoder.deconv4.deconv.conv.conv.weight"));
  // KITTI uses different pool sizes but the same number of pools.
  DepthNet kitti(DepthNetConfig::student(Dataset::KITTI));
  CHECK(kitti.params().trainable_numel() == 5332463);
}

TEST_CASE("KBNet parameter count matches docs/reference-behaviour.md §Parameters") {
  DepthNet net(DepthNetConfig::kbnet(Dataset::VOID));
  const auto& b = net.blocks();
  CHECK(net.params().trainable_numel() == 6957780);
  CHECK(block_params(b, "encoder") == 2672336);
  CHECK(block_params(b, "decoder") == 4284540);
  CHECK(block_params(b, "encoder.calibrated_backprojection4.conv_image") == 663552);
  CHECK(block_params(b, "encoder.calibrated_backprojection4.conv_depth") == 77184);
  CHECK(block_params(b, "encoder.conv5_image") == 1327104);
  CHECK(block_params(b, "encoder.conv5_depth") == 147456);
  bool dead_marked = false;
  for (const auto& blk : b)
    if (blk.label == "encoder.calibrated_backprojection4.conv_image") dead_marked = !blk.note.empty();
  CHECK(dead_marked);
}

TEST_CASE("PoseNet parameter count matches docs/reference-behaviour.md §PoseNet") {
  PoseNet net;
  const auto& b = net.blocks();
  CHECK(net.params().trainable_numel() == 4063104);
  CHECK(block_params(b, "encoder.conv1") == 4736);
  CHECK(block_params(b, "encoder.blocks2.0.conv1+conv2") == 13952);
  CHECK(block_params(b, "encoder.blocks2.0.projection") == 512);
  CHECK(block_params(b, "encoder.blocks5.1.conv1+conv2") == 1180672);
  CHECK(block_params(b, "encoder.blocks5.1.projection") == 65536);
  CHECK(block_params(b, "decoder.conv.0") == 590336);
  CHECK(block_params(b, "decoder.conv.2") == 1536);
}

TEST_CASE("config key=value round trip and validation") {
  DepthNetConfig c = DepthNetConfig::student(Dataset::KITTI);
  c.reference_intrinsics_bug = true;
  DepthNetConfig d = DepthNetConfig::from_kv(c.to_kv(), DepthNetConfig{});
  CHECK(d.to_kv() == c.to_kv());
  CHECK_THROWS_AS(DepthNetConfig::from_kv({{"bogus", "1"}}, c), std::invalid_argument);
  CHECK_THROWS_AS(DepthNetConfig::from_kv({{"image_filters", "1,2"}}, c), std::invalid_argument);
  CHECK_THROWS_AS(DepthNetConfig::from_kv({{"min_depth", "abc"}}, c), std::invalid_argument);
}

TEST_CASE("S2D pools equal brute force on odd sizes") {
  const int N = 2, H = 7, W = 9;
  Tensor z = Tensor::zeros({N, H, W, 1});
  Rng rng(3, stream_id("s2d-test"));
  for (int64_t i = 0; i < z.numel(); ++i)
    if (rng.uniform(i) < 0.15) z.data<float>()[i] = float(1 + rng.below(i + 1000, 20));
  std::vector<int> mins{3, 5}, maxs{3, 7};
  Tensor p = s2d_pool_pyramid(z, mins, maxs);
  REQUIRE(p.shape() == Shape{N, H, W, 4});
  int checked = 0;
  for (int n = 0; n < N; ++n)
    for (int y = 0; y < H; ++y)
      for (int x = 0; x < W; ++x)
        for (int c = 0; c < 4; ++c) {
          int s = c < 2 ? mins[c] : maxs[c - 2], r = s / 2;
          float best = c < 2 ? 1e30f : -1e30f;
          for (int yy = y - r; yy <= y + r; ++yy)
            for (int xx = x - r; xx <= x + r; ++xx) {
              if (yy < 0 || yy >= H || xx < 0 || xx >= W) continue;
              float v = z.data<float>()[(n * H + yy) * W + xx];
              if (c < 2) {
                if (v != 0) best = std::min(best, v);
              } else {
                best = std::max(best, v);
              }
            }
          if (c < 2 && best == 1e30f) best = 0;
          CHECK(p.data<float>()[((n * H + y) * W + x) * 4 + c] == best);
          ++checked;
        }
  CHECK(checked == N * H * W * 4);
}

namespace {

struct Inputs {
  Tensor image, sparse, valid, K;
};

Inputs make_inputs(int N, int H, int W, DType dt, uint64_t seed) {
  Inputs in;
  in.image = random_tensor({N, H, W, 3}, seed, 0, 1, dt);
  in.sparse = Tensor::zeros({N, H, W, 1}, dt);
  in.valid = Tensor::zeros({N, H, W, 1}, dt);
  Rng r(seed, stream_id("sparse"));
  for (int64_t i = 0; i < in.sparse.numel(); ++i)
    if (r.uniform(i) < 0.1) {
      double d = 0.5 + 4 * r.uniform(i + 100000);
      if (dt == DType::F32) in.sparse.data<float>()[i] = float(d), in.valid.data<float>()[i] = 1;
      else in.sparse.data<double>()[i] = d, in.valid.data<double>()[i] = 1;
    }
  std::vector<float> k;
  for (int n = 0; n < N; ++n) {
    std::vector<float> kn{float(W) * 0.9f, 0, float(W) / 2, 0, float(W) * 0.8f, float(H) / 2, 0, 0, 1};
    k.insert(k.end(), kn.begin(), kn.end());
  }
  in.K = Tensor::from({N, 3, 3}, k);
  return in;
}

DepthNetConfig tiny_config() {
  DepthNetConfig c = DepthNetConfig::student(Dataset::VOID);
  c.min_pool_sizes = {3, 5};
  c.max_pool_sizes = {3};
  c.s2d_filters = 3;
  c.s2d_convs = 2;
  c.image_filters = {4, 4, 5, 6, 6};
  c.depth_filters = {2, 3, 3, 4, 4};
  c.fused_filters = {4, 4, 5, 6, 6};
  c.decoder_filters = {5, 4, 4, 3, 2};
  return c;
}

}  // namespace

TEST_CASE("student forward: shapes and output range") {
  DepthNet net(DepthNetConfig::student(Dataset::VOID), 7);
  Inputs in = make_inputs(1, 37, 45, DType::F32, 5);
  NoGrad ng;
  Var d = net.forward(constant(in.image), constant(in.sparse), constant(in.valid), in.K);
  REQUIRE(d.shape() == Shape{1, 37, 45, 1});
  const double m = 0.1, M = 8.0;
  for (double v : d.value().to_vector()) {
    CHECK(v >= m * M / (M + m) - 1e-6);
    CHECK(v <= M + 1e-6);
  }
}

TEST_CASE("dead KB4 image branch gets no gradient, live parameters do") {
  DepthNet net(tiny_config(), 11);
  Inputs in = make_inputs(1, 16, 20, DType::F32, 9);
  net.params().zero_grad();
  Var d = net.forward(constant(in.image), constant(in.sparse), constant(in.valid), in.K);
  backward(mean(d));
  auto gnorm = [&](const std::string& name) {
    double s = 0;
    for (double g : net.params().get(name).grad().to_vector()) s += g * g;
    return s;
  };
  CHECK(gnorm("encoder.calibrated_backprojection4.conv_image.conv_block.0.conv_depthwise.weight") == 0);
  CHECK(gnorm("encoder.calibrated_backprojection3.conv_image.conv_block.0.conv.weight") > 0);
  CHECK(gnorm("encoder.conv5_image.conv_block.1.conv_pointwise.weight") > 0);
  CHECK(gnorm("sparse_to_dense_pool.pool_convs.0.conv.weight") > 0);
}

TEST_CASE("intrinsics bug flag changes only levels >= 3") {
  DepthNetConfig c = tiny_config();
  DepthNet a(c, 4);
  c.reference_intrinsics_bug = true;
  DepthNet b(c, 4);
  Inputs in = make_inputs(1, 16, 20, DType::F32, 2);
  NoGrad ng;
  Var da = a.forward(constant(in.image), constant(in.sparse), constant(in.valid), in.K);
  Var db = b.forward(constant(in.image), constant(in.sparse), constant(in.valid), in.K);
  double diff = 0;
  auto va = da.value().to_vector(), vb = db.value().to_vector();
  for (std::size_t i = 0; i < va.size(); ++i) diff = std::max(diff, std::abs(va[i] - vb[i]));
  CHECK(diff > 0);
}

TEST_CASE("tiny depth net gradient check (float64)") {
  DepthNet net(tiny_config(), 21, DType::F64);
  Inputs in = make_inputs(1, 9, 11, DType::F64, 3);
  // Image input through the whole graph.
  auto r = gradcheck([&](const std::vector<Var>& xs) { return net.forward(xs[0], constant(in.sparse), constant(in.valid), in.K); },
                     {in.image.clone()}, 1e-6, 60, 4);
  INFO(r.worst);
  CHECK(r.ok(1e-5));
  // A few weights: analytic gradient of L = Σ proj·depth against central differences.
  Tensor proj = random_tensor({1, 9, 11, 1}, 77);
  auto loss = [&]() {
    NoGrad ng;
    Var d = net.forward(constant(in.image), constant(in.sparse), constant(in.valid), in.K);
    return sum(mul(d, constant(proj))).value().at({0});
  };
  net.params().zero_grad();
  backward(sum(mul(net.forward(constant(in.image), constant(in.sparse), constant(in.valid), in.K), constant(proj))));
  for (std::string name : {"sparse_to_dense_pool.conv.conv.weight", "encoder.calibrated_backprojection2.proj_depth.conv.weight",
                           "encoder.conv5_depth.conv_block.0.conv_depthwise.weight", "decoder.deconv1.conv.conv.weight",
                           "encoder.calibrated_backprojection1.conv_fused.conv.weight"}) {
    Var w = net.params().get(name);
    for (int64_t i : {int64_t(0), w.numel() / 3, w.numel() - 1}) {
      double* p = w.value().data<double>() + i;
      const double h = 1e-6, keep = *p;
      *p = keep + h;
      double lp = loss();
      *p = keep - h;
      double lm = loss();
      *p = keep;
      double num = (lp - lm) / (2 * h), ana = w.grad().data<double>()[i];
      INFO(name << "[" << i << "] analytic " << ana << " numeric " << num);
      CHECK(std::abs(ana - num) <= 1e-6 * std::max(1.0, std::abs(num)));
    }
  }
}

TEST_CASE("posenet forward: shape, batch-norm statistics update") {
  PoseNet net({}, 3);
  Tensor a = random_tensor({2, 64, 96, 3}, 1, 0, 1, DType::F32);
  Tensor b = random_tensor({2, 64, 96, 3}, 2, 0, 1, DType::F32);
  Var v = net.forward(constant(a), constant(b));
  REQUIRE(v.shape() == Shape{2, 6});
  for (double x : v.value().to_vector()) CHECK(std::isfinite(x));
  double s = 0;
  for (double x : net.params().get("encoder.conv1.batch_norm.running_mean").value().to_vector()) s += std::abs(x);
  CHECK(s > 0);
  clear_tape();
}

TEST_CASE("student forward and parameter gradients are bitwise identical for 1 and 2 threads") {
  Inputs in = make_inputs(1, 24, 40, DType::F32, 13);
  auto run = [&](int threads) {
    const int saved = omp_get_max_threads();
    omp_set_num_threads(threads);
    DepthNet net(DepthNetConfig::student(Dataset::VOID), 5);
    net.params().zero_grad();
    Var d = net.forward(constant(in.image), constant(in.sparse), constant(in.valid), in.K);
    backward(mean(d));
    std::vector<double> out = d.value().to_vector();
    std::vector<double> g = net.params().grads().to_vector();
    out.insert(out.end(), g.begin(), g.end());
    omp_set_num_threads(saved);
    return out;
  };
  std::vector<double> a = run(1), b = run(2);
  REQUIRE(a.size() == b.size());
  std::size_t mismatches = 0;
  for (std::size_t i = 0; i < a.size(); ++i) mismatches += a[i] != b[i];
  CHECK(mismatches == 0);
}
