// Gradient checks in double precision (central differences, random projection) for every engine op.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <tuple>

#include "tests/cases/conv_cases.h"
#include "engine/gradcheck.h"
#include "engine/ops.h"

using namespace mondi;

namespace {
void expect_ok(const GradcheckResult& r, const char* what, double tol = 1e-6) {
  INFO(what << ": max rel err " << r.max_rel_err << " (" << r.worst << ")");
  CHECK(r.accumulates);
  CHECK(r.max_rel_err <= tol);
}
using Fn = std::function<Var(const std::vector<Var>&)>;
}  // namespace

TEST_CASE("gradcheck: elementwise ops with broadcasting over channels and batch") {
  Tensor a = random_tensor({2, 3, 4, 5}, 1), b = random_tensor({2, 3, 4, 5}, 2, 0.5, 2.0);
  Tensor bc = random_tensor({2, 3, 4, 1}, 3, 0.5, 2.0), bb = random_tensor({1, 3, 4, 5}, 4, 0.5, 2.0);
  Tensor bch = random_tensor({1, 1, 1, 5}, 5, 0.5, 2.0);
  expect_ok(gradcheck([](auto& v) { return add(v[0], v[1]); }, {a, bc}), "add over channels");
  expect_ok(gradcheck([](auto& v) { return sub(v[0], v[1]); }, {a, bb}), "sub over batch");
  expect_ok(gradcheck([](auto& v) { return mul(v[0], v[1]); }, {a, bch}), "mul per channel");
  expect_ok(gradcheck([](auto& v) { return div(v[0], v[1]); }, {a, b}), "div");
  expect_ok(gradcheck([](auto& v) { return div(v[1], v[0]); }, {bc, a}), "div broadcast numerator");
  expect_ok(gradcheck([](auto& v) { return add_scalar(mul_scalar(v[0], -1.5), 2.0); }, {a}), "scalar ops");
  expect_ok(gradcheck([](auto& v) { return exp(v[0]); }, {a}), "exp");
  expect_ok(gradcheck([](auto& v) { return log(v[0]); }, {b}), "log");
  expect_ok(gradcheck([](auto& v) { return sqrt(v[0]); }, {b}), "sqrt");
  expect_ok(gradcheck([](auto& v) { return square(v[0]); }, {a}), "square");
  // abs and clamp: values kept away from the kinks by construction of the inputs.
  Tensor away = random_tensor({3, 7}, 6, 0.1, 1.0);
  for (int64_t i = 0; i < away.numel(); i += 2) away.data<double>()[i] *= -1;
  expect_ok(gradcheck([](auto& v) { return abs(v[0]); }, {away}), "abs");
  expect_ok(gradcheck([](auto& v) { return clamp(v[0], -0.5, 0.55); }, {away}), "clamp");
  CHECK_THROWS_WITH_AS(add(Var(a), Var(random_tensor({2, 3, 5, 5}, 1))), doctest::Contains("cannot broadcast"),
                       std::invalid_argument);
}

TEST_CASE("gradcheck: activations") {
  Tensor away = random_tensor({2, 5, 3}, 7, 0.05, 1.0);
  for (int64_t i = 0; i < away.numel(); i += 3) away.data<double>()[i] *= -1;
  expect_ok(gradcheck([](auto& v) { return relu(v[0]); }, {away}), "relu");
  expect_ok(gradcheck([](auto& v) { return leaky_relu(v[0], 0.2); }, {away}), "leaky_relu");
  expect_ok(gradcheck([](auto& v) { return sigmoid(v[0]); }, {random_tensor({4, 9}, 8, -4, 4)}), "sigmoid");
}

TEST_CASE("gradcheck: shape ops and reductions") {
  Tensor a = random_tensor({2, 3, 4, 2}, 9), b = random_tensor({2, 3, 4, 3}, 10), c = random_tensor({2, 3, 4, 1}, 11);
  expect_ok(gradcheck([](auto& v) { return concat({v[0], v[1], v[2]}); }, {a, b, c}), "concat channels");
  expect_ok(gradcheck([](auto& v) { return concat({v[0], v[1]}, 0); }, {a, a}), "concat batch");
  expect_ok(gradcheck([](auto& v) { return concat({v[0], v[1], v[0]}, 2); }, {a, random_tensor({2, 3, 1, 2}, 13)}),
            "concat width, one input twice");
  expect_ok(gradcheck([](auto& v) { return mul(concat({v[0], v[0]}), concat({v[0], v[0]})); }, {c}),
            "concat of one input twice, used twice");
  expect_ok(gradcheck([](auto& v) { return mul(split(v[0], {1, 2})[1], split(v[0], {1, 2})[1]); }, {b}), "split");
  expect_ok(gradcheck([](auto& v) { return slice(v[0], 2, 1, 2); }, {b}), "slice");
  expect_ok(gradcheck([](auto& v) { return reshape(v[0], {6, 8}); }, {a}), "reshape");
  Tensor img = random_tensor({2, 7, 9, 3}, 12);
  expect_ok(gradcheck([](auto& v) { return resize_nearest(v[0], 14, 18); }, {img}), "resize x2");
  expect_ok(gradcheck([](auto& v) { return resize_nearest(v[0], 4, 5); }, {img}), "resize down");
  expect_ok(gradcheck([](auto& v) { return resize_nearest(v[0], 11, 13); }, {img}), "resize odd");
  expect_ok(gradcheck([](auto& v) { return sum(v[0]); }, {img}), "sum");
  expect_ok(gradcheck([](auto& v) { return mean(v[0]); }, {img}), "mean");
  expect_ok(gradcheck([](auto& v) { return mean(v[0], {1, 2}); }, {img}), "mean over H,W");
  expect_ok(gradcheck([](auto& v) { return sum(v[0], {0, 3}); }, {img}), "sum over N,C");
}

TEST_CASE("resize_nearest follows PyTorch's legacy nearest rule") {
  Tensor x = Tensor::from({1, 1, 3, 1}, std::vector<double>{10, 20, 30});
  Var y = resize_nearest(Var(x), 1, 7);  // src = floor(dst * 3 / 7)
  std::vector<double> expect{10, 10, 10, 20, 20, 30, 30};
  CHECK(y.value().to_vector() == expect);
}

TEST_CASE("gradcheck: batch norm (training mode) and strided max pool") {
  Tensor x = random_tensor({2, 3, 5, 4}, 13), gm = random_tensor({4}, 14, 0.5, 1.5), bt = random_tensor({4}, 15);
  expect_ok(gradcheck(
                [](auto& v) {
                  return batch_norm_train(v[0], v[1], v[2], Tensor::zeros({4}, DType::F64), Tensor::full({4}, 1.0, DType::F64));
                },
                {x, gm, bt}),
            "batch_norm");
  Tensor p = random_tensor({2, 7, 9, 3}, 16);  // distinct values: the arg-max is locally constant
  expect_ok(gradcheck([](auto& v) { return max_pool2d(v[0], 3, 2, 1); }, {p}), "max_pool 3x3 s2 p1");
}

TEST_CASE("gradcheck: convolutions (strided, padded, grouped, depthwise, odd sizes)") {
  for (const cases::ConvCase& c : cases::conv_cases(cases::kGradCheck)) {
    Tensor x = random_tensor({c.N, c.H, c.W, c.Cin}, 20 + c.KH + c.H);
    Tensor w = random_tensor({c.KH, c.KW, c.Cin / c.groups, c.Cout}, 30 + c.Cout);
    Conv2dArgs a{c.stride, c.pad, c.groups};
    INFO("conv " << c.Cin << "->" << c.Cout << " k" << c.KH << "x" << c.KW << " s" << c.stride << " g" << c.groups);
    expect_ok(gradcheck([a](auto& v) { return conv2d(v[0], v[1], a); }, {x, w}), "conv2d");
  }
  Tensor x = random_tensor({2, 7, 9, 4}, 40), wd = random_tensor({3, 3, 1, 4}, 41), wp = random_tensor({1, 1, 4, 6}, 42);
  expect_ok(gradcheck([](auto& v) { return depthwise_separable_conv2d(v[0], v[1], v[2], 2); }, {x, wd, wp}),
            "depthwise separable");
  // Fused activations: y = φ(x ⋆ w) (outputs land on the kink with probability ~0 for random inputs).
  for (const ConvActivation act : {ConvActivation::leaky(0.2), ConvActivation::relu()}) {
    INFO("fused activation kind " << int(act.kind));
    Tensor xa = random_tensor({2, 7, 9, 3}, 43), wa = random_tensor({3, 3, 3, 5}, 44);
    expect_ok(gradcheck([act](auto& v) { return conv2d(v[0], v[1], {2, 1, 1, act}); }, {xa, wa}), "conv2d + act");
    expect_ok(gradcheck([act](auto& v) { return depthwise_separable_conv2d(v[0], v[1], v[2], 1, act); }, {x, wd, wp}),
              "depthwise separable + act");
  }
}

TEST_CASE("conv2d_upsampled: gradient check, and the same function as conv2d of resize_nearest") {
  struct Case {
    int N, h, w, Cin, Cout;
  };
  const ConvActivation acts[3] = {ConvActivation{}, ConvActivation::leaky(0.2), ConvActivation::relu()};
  int seed = 0;
  for (const Case c : {Case{2, 3, 4, 3, 5}, Case{1, 1, 1, 2, 3}, Case{1, 4, 2, 4, 2}}) {
    for (const ConvActivation act : acts) {
      INFO("x " << c.N << "x" << c.h << "x" << c.w << "x" << c.Cin << " -> " << c.Cout << " act " << int(act.kind));
      ++seed;
      const Tensor x = random_tensor({c.N, c.h, c.w, c.Cin}, 100 + seed), w = random_tensor({3, 3, c.Cin, c.Cout}, 200 + seed);
      expect_ok(gradcheck([act](auto& v) { return conv2d_upsampled(v[0], v[1], act); }, {x, w}), "conv2d_upsampled");
      // Against the two ops it replaces, in double: values and both gradients.
      const Tensor probe = random_tensor({c.N, 2 * c.h, 2 * c.w, c.Cout}, 300 + seed);
      Tensor out[2], dx[2], dw[2];
      for (int f = 0; f < 2; ++f) {
        Var xv(x.clone(), true), wv(w.clone(), true);
        const Var y = f ? conv2d_upsampled(xv, wv, act)
                        : conv2d(resize_nearest(xv, 2 * c.h, 2 * c.w), wv, Conv2dArgs{1, 1, 1, act});
        backward(sum(mul(y, constant(probe))));
        out[f] = y.value(), dx[f] = xv.grad(), dw[f] = wv.grad();
      }
      for (const auto& [a, b, what] : {std::tuple{&out[0], &out[1], "y"}, {&dx[0], &dx[1], "dx"}, {&dw[0], &dw[1], "dw"}}) {
        REQUIRE(a->shape() == b->shape());
        double m = 0;
        for (int64_t i = 0; i < a->numel(); ++i) m = std::max(m, std::abs(a->data<double>()[i] - b->data<double>()[i]));
        INFO(what);
        CHECK(m < 1e-12);
      }
    }
  }
}

TEST_CASE("conv2d_upsampled in float (fast kernels) matches the float64 reference of conv2d of resize_nearest") {
  struct Case {
    int N, h, w, Cin, Cout;
  };
  // Few output channels (tap-column path), many (direct path), odd sizes, and phases large enough for
  // Winograd F(2x2, 2x2) in all three passes.
  for (const Case c : {Case{1, 9, 11, 6, 12}, Case{2, 5, 7, 16, 40}, Case{1, 12, 16, 24, 24}, Case{1, 3, 2, 33, 7},
                       Case{1, 90, 90, 32, 33}}) {
    INFO("x " << c.N << "x" << c.h << "x" << c.w << "x" << c.Cin << " -> " << c.Cout);
    const Tensor x = random_tensor({c.N, c.h, c.w, c.Cin}, 400 + c.Cout), w = random_tensor({3, 3, c.Cin, c.Cout}, 500 + c.Cin);
    const Tensor probe = random_tensor({c.N, 2 * c.h, 2 * c.w, c.Cout}, 600);
    Tensor out[2], dx[2], dw[2];
    for (int f = 0; f < 2; ++f) {
      const DType dt = f ? DType::F32 : DType::F64;
      Var xv(x.to(dt), true), wv(w.to(dt), true);
      const Var y = f ? conv2d_upsampled(xv, wv, ConvActivation::leaky(0.2))
                      : conv2d(resize_nearest(xv, 2 * c.h, 2 * c.w), wv, Conv2dArgs{1, 1, 1, ConvActivation::leaky(0.2)});
      backward(sum(mul(y, constant(probe.to(dt)))));
      out[f] = y.value().to(DType::F64), dx[f] = xv.grad().to(DType::F64), dw[f] = wv.grad().to(DType::F64);
    }
    for (const auto& [a, b, what] : {std::tuple{&out[0], &out[1], "y"}, {&dx[0], &dx[1], "dx"}, {&dw[0], &dw[1], "dw"}}) {
      REQUIRE(a->shape() == b->shape());
      double m = 0, scale = 0;
      for (int64_t i = 0; i < a->numel(); ++i) {
        m = std::max(m, std::abs(a->data<double>()[i] - b->data<double>()[i]));
        scale = std::max(scale, std::abs(a->data<double>()[i]));
      }
      INFO(what << ": max abs diff " << m << " of max " << scale);
      CHECK(m <= 2e-6 * scale * std::sqrt(9.0 * c.Cin * 4 * c.h * c.w));
    }
  }
  CHECK_THROWS_WITH_AS(conv2d_upsampled(constant(Tensor::zeros({1, 2, 2, 3})), constant(Tensor::zeros({3, 3, 4, 2}))),
                       "conv2d_upsampled: weight [3,3,4,2] must be [3][3][3][Cout] for input [1,2,2,3]",
                       std::invalid_argument);
}

TEST_CASE("fused conv activation equals conv followed by the activation op, values and gradients, bit for bit") {
  struct Case {
    int Cin, Cout, k, stride, groups;
  };
  for (const Case c : {Case{5, 24, 3, 1, 1}, Case{16, 40, 1, 1, 1}, Case{12, 12, 3, 2, 12}, Case{6, 9, 3, 1, 3}}) {
    for (const bool leaky : {true, false}) {
      INFO("conv " << c.Cin << "->" << c.Cout << " k" << c.k << " s" << c.stride << " g" << c.groups
                   << (leaky ? " leaky" : " relu"));
      Tensor xv = random_tensor({2, 9, 13, c.Cin}, 50 + c.Cout).to(DType::F32);
      Tensor wv = random_tensor({c.k, c.k, c.Cin / c.groups, c.Cout}, 60 + c.Cout).to(DType::F32);
      Tensor gv = random_tensor({2, (9 - 1) / c.stride + 1, (13 - 1) / c.stride + 1, c.Cout}, 70).to(DType::F32);
      Var outs[2], xs[2], ws[2];
      for (int f = 0; f < 2; ++f) {
        xs[f] = Var(xv.clone(), true);
        ws[f] = Var(wv.clone(), true);
        const Conv2dArgs plain{c.stride, c.k / 2, c.groups};
        Conv2dArgs fused = plain;
        fused.act = leaky ? ConvActivation::leaky(0.2) : ConvActivation::relu();
        outs[f] = f ? conv2d(xs[f], ws[f], fused)
                    : (leaky ? leaky_relu(conv2d(xs[f], ws[f], plain), 0.2) : relu(conv2d(xs[f], ws[f], plain)));
        backward(outs[f], gv);
      }
      auto same = [](const Tensor& a, const Tensor& b) {
        const float *p = a.data<float>(), *q = b.data<float>();
        for (int64_t i = 0; i < a.numel(); ++i)
          if (!(p[i] == q[i])) return false;
        return true;
      };
      CHECK(same(outs[0].value(), outs[1].value()));
      CHECK(same(xs[0].grad(), xs[1].grad()));
      CHECK(same(ws[0].grad(), ws[1].grad()));
    }
  }
}

TEST_CASE("conv2d rejects mismatched shapes with a clear message") {
  Var x(Tensor::zeros({1, 5, 5, 3})), w(Tensor::zeros({3, 3, 4, 8}));
  CHECK_THROWS_WITH_AS(conv2d(x, w), doctest::Contains("expects 4 input channels"), std::invalid_argument);
}
