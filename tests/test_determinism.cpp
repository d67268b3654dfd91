// Same seed, same data ⇒ the same bits, for 1 and 2 threads and across runs: a few Adam steps of a
// small conv net (conv, depthwise-separable, strided, resize, concat, batch norm, reductions).
#include <doctest/doctest.h>

#include <omp.h>

#include <cstring>
#include <vector>

#include "engine/adam.h"
#include "engine/gradcheck.h"
#include "engine/ops.h"
#include "engine/parameters.h"

using namespace mondi;

namespace {

std::vector<float> train_small_net(int threads, int steps = 4) {
  omp_set_num_threads(threads);
  ParamStore ps;
  Var w0 = ps.create("conv0", {3, 3, 3, 16}, Init::xavier_normal(27, 144));
  Var w1 = ps.create("conv1", {3, 3, 16, 24}, Init::xavier_normal(144, 216));
  Var wd = ps.create("dw", {3, 3, 1, 24}, Init::xavier_normal(9, 216));
  Var wp = ps.create("pw", {1, 1, 24, 16}, Init::xavier_normal(24, 16));
  Var g = ps.create("bn.gamma", {16}, Init::ones());
  Var b = ps.create("bn.beta", {16}, Init::zeros());
  Var wo = ps.create("out", {3, 3, 32, 1}, Init::xavier_normal(288, 9));
  Tensor rm = Tensor::zeros({16}), rv = Tensor::full({16}, 1.0);
  ps.finalize(1234);
  Adam opt(ps);
  opt.set_lr(1e-3);
  Tensor img = random_tensor({2, 37, 45, 3}, 5, 0, 1, DType::F32);
  Tensor target = random_tensor({2, 37, 45, 1}, 6, 0, 1, DType::F32);
  for (int step = 0; step < steps; ++step) {
    ps.zero_grad();
    Var x = leaky_relu(conv2d(constant(img), w0), 0.2);                   // 37x45x16
    Var y = leaky_relu(conv2d(x, w1, {2, 1, 1}), 0.2);                     // 19x23x24
    Var z = depthwise_separable_conv2d(y, wd, wp, 1);                      // 19x23x16
    z = relu(batch_norm_train(z, g, b, rm, rv));
    Var u = resize_nearest(z, 37, 45);
    Var o = conv2d(concat({u, x}), wo);
    Var loss = mean(abs(sub(sigmoid(o), constant(target))));
    backward(loss);
    opt.step();
  }
  std::vector<float> out(ps.values().numel());
  std::memcpy(out.data(), ps.values().data<float>(), out.size() * sizeof(float));
  return out;
}

}  // namespace

TEST_CASE("a few optimisation steps give bit-identical parameters for 1 and 2 threads and across runs") {
  int saved = omp_get_max_threads();
  std::vector<float> a = train_small_net(1);
  std::vector<float> b = train_small_net(2);
  std::vector<float> c = train_small_net(2);
  omp_set_num_threads(saved);
  REQUIRE(a.size() == b.size());
  CHECK(std::memcmp(a.data(), b.data(), a.size() * sizeof(float)) == 0);
  CHECK(std::memcmp(b.data(), c.data(), b.size() * sizeof(float)) == 0);
  // Training did move the parameters (so the comparison above is not of untouched initial values).
  std::vector<float> init = train_small_net(2, 0);
  int moved = 0;
  for (size_t i = 0; i < a.size(); ++i) moved += a[i] != init[i];
  CHECK(moved > int(a.size()) * 9 / 10);
}
