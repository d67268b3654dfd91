// Tape semantics, parameter arena, Adam.
#include <doctest/doctest.h>

#include <cmath>
#include <memory>
#include <utility>
#include <vector>

#include "engine/adam.h"
#include "engine/gradcheck.h"
#include "engine/ops.h"
#include "engine/parameters.h"

using namespace mondi;

TEST_CASE("backward walks the tape in reverse and sums fan-in") {
  Var x(Tensor::from({3}, std::vector<double>{1, 2, 3}), true, "x");
  Var y = mul(x, x);      // x²
  Var z = add(y, x);      // x² + x  (x used twice: fan-in)
  Var l = sum(z);
  CHECK(tape_op_names() == std::vector<std::string>{"mul", "add", "sum"});
  backward(l);
  CHECK(tape_size() == 0);
  for (int i = 0; i < 3; ++i) CHECK(x.grad().data<double>()[i] == doctest::Approx(2 * (i + 1) + 1));
  // Gradients accumulate across backward calls.
  backward(sum(mul(x, x)));
  CHECK(x.grad().data<double>()[0] == doctest::Approx(3 + 2));
  x.zero_grad();
  CHECK(x.grad().data<double>()[0] == 0);
}

TEST_CASE("the reverse pass frees what a record saved as soon as it has walked past it") {
  // b saves a sentinel, as an op saves its input; a runs after b in the reverse pass and must find b's
  // closure (and with it every tensor b saved) already gone, not merely at the end of backward().
  Var x(Tensor::from({2}, std::vector<double>{1, 2}), true, "x");
  std::weak_ptr<int> saved_by_b;
  std::weak_ptr<VarImpl> out_of_b;
  bool b_gone_when_a_ran = false;
  Var loss;
  {
    Var a = record_op("a", x.value().clone(), {x}, [x, &saved_by_b, &out_of_b, &b_gone_when_a_ran](const Tensor& g) {
      b_gone_when_a_ran = saved_by_b.expired() && out_of_b.expired();
      x.grad().add_(g);
    });
    auto sentinel = std::make_shared<int>(7);
    saved_by_b = sentinel;
    Var b = record_op("b", a.value().clone(), {a}, [a, sentinel](const Tensor& g) { a.grad().add_(g); });
    out_of_b = b.shared();
    loss = sum(b);
  }
  CHECK(!saved_by_b.expired());
  backward(loss);
  CHECK(b_gone_when_a_ran);
  CHECK(x.grad().data<double>()[1] == 1);
}

TEST_CASE("a concatenation or upsampling feeding a convolution is freed after the forward and remade bit for bit") {
  // The same graph twice: once as it runs, once with an extra handle on the concatenation's and the
  // upsampling's values, which keeps them from being dropped. Outputs and gradients must be identical.
  auto make = [](int64_t n, uint32_t seed) {
    Tensor t = Tensor::empty({n});
    float* p = t.data<float>();
    for (int64_t i = 0; i < n; ++i) p[i] = float(int((i * 2654435761u + seed) % 2001) - 1000) / 1000.0f;
    return t;
  };
  struct Run {
    std::vector<float> out, ga, gb, gw1, gw2;
    bool dropped = false;
  };
  auto run = [&](bool keep) {
    Var a(make(2 * 5 * 6 * 3, 1).reshape({2, 5, 6, 3}), true), b(make(2 * 5 * 6 * 2, 2).reshape({2, 5, 6, 2}), true);
    Var w1(make(3 * 3 * 5 * 4, 3).reshape({3, 3, 5, 4}), true), w2(make(3 * 3 * 4 * 2, 4).reshape({3, 3, 4, 2}), true);
    Run r;
    Var loss;
    {
      Var c = concat({a, b}, -1);
      Tensor hold_c = keep ? c.value() : Tensor();
      Var y = conv2d(c, w1, {1, -1, 1, {ConvActivation::Kind::Leaky, 0.1}});
      r.dropped = !c.impl()->value.defined();
      Var u = resize_nearest(y, 10, 12);
      Tensor hold_u = keep ? u.value() : Tensor();
      Var z = conv2d(u, w2);
      r.dropped = r.dropped && !u.impl()->value.defined();
      r.out = std::vector<float>(z.value().data<float>(), z.value().data<float>() + z.numel());
      loss = sum(mul(z, z));
    }
    backward(loss);
    auto grad = [](const Var& v) { return std::vector<float>(v.grad().data<float>(), v.grad().data<float>() + v.numel()); };
    r.ga = grad(a), r.gb = grad(b), r.gw1 = grad(w1), r.gw2 = grad(w2);
    return r;
  };
  const Run dropped = run(false), kept = run(true);
  CHECK(dropped.dropped);
  CHECK(!kept.dropped);
  CHECK(dropped.out == kept.out);
  CHECK(dropped.ga == kept.ga);
  CHECK(dropped.gb == kept.gb);
  CHECK(dropped.gw1 == kept.gw1);
  CHECK(dropped.gw2 == kept.gw2);
  // A later forward read of a dropped value remakes it.
  Var a(make(6, 5).reshape({1, 1, 2, 3}), true), b(make(2, 6).reshape({1, 1, 2, 1}), true);
  Var c = concat({a, b}, -1);
  const std::vector<float> before(c.value().data<float>(), c.value().data<float>() + 8);
  Var y = conv2d(c, Var(make(4, 7).reshape({1, 1, 4, 1}), true));
  CHECK(!c.impl()->value.defined());
  CHECK(std::vector<float>(c.value().data<float>(), c.value().data<float>() + 8) == before);
  clear_tape();
}

TEST_CASE("concat is its element-wise definition, forward and backward, for narrow and wide pieces") {
  // Channel pieces of 1, 3, 8 and 17 floats per pixel on a map large enough to run in parallel; the
  // 3-channel piece is also used on its own, so its gradient is added to, not written.
  const int64_t N = 2, H = 50, W = 70, P = N * H * W;
  const std::vector<int64_t> widths{1, 3, 8, 17};
  auto value = [](int64_t i, int64_t p, int64_t c) { return float((i * 131 + p * 7 + c * 3) % 97) - 48.f; };
  std::vector<Var> xs;
  for (std::size_t i = 0; i < widths.size(); ++i) {
    Tensor t = Tensor::empty({N, H, W, widths[i]});
    for (int64_t p = 0; p < P; ++p)
      for (int64_t c = 0; c < widths[i]; ++c) t.data<float>()[p * widths[i] + c] = value(int64_t(i), p, c);
    xs.emplace_back(t, i != 2);  // the 8-channel piece is a constant
  }
  Var y = concat(xs, -1);
  REQUIRE(y.shape() == Shape{N, H, W, 29});
  bool same = true;
  for (int64_t p = 0; p < P; ++p)
    for (int64_t i = 0, off = 0; i < 4; off += widths[std::size_t(i)], ++i)
      for (int64_t c = 0; c < widths[std::size_t(i)]; ++c) same = same && y.value().data<float>()[p * 29 + off + c] == value(i, p, c);
  CHECK(same);
  Tensor seed = Tensor::empty(y.shape());
  for (int64_t k = 0; k < seed.numel(); ++k) seed.data<float>()[k] = float(k % 13) - 6.f;
  Tensor seed_own = Tensor::full(xs[1].shape(), 0.5);
  backward({y, mul_scalar(xs[1], 1.0)}, {seed, seed_own});
  CHECK(!xs[2].has_grad());
  same = true;
  for (int64_t p = 0; p < P; ++p)
    for (int64_t i = 0, off = 0; i < 4; off += widths[std::size_t(i)], ++i) {
      if (i == 2) continue;
      for (int64_t c = 0; c < widths[std::size_t(i)]; ++c) {
        const float want = seed.data<float>()[p * 29 + off + c] + (i == 1 ? 0.5f : 0.f);
        same = same && xs[std::size_t(i)].grad().data<float>()[p * widths[std::size_t(i)] + c] == want;
      }
    }
  CHECK(same);
}

TEST_CASE("resize_nearest is its definition, forward and backward, up, down and by odd factors") {
  // y[n][oy][ox][c] = x[n][⌊oy·H/Ho⌋][⌊ox·W/Wo⌋][c]; dx sums dy over the output pixels taken from it.
  const int64_t N = 2, H = 7, W = 9, C = 3;
  for (const auto& [Ho, Wo] : std::vector<std::pair<int64_t, int64_t>>{{14, 18}, {4, 5}, {11, 13}, {7, 9}, {30, 40}}) {
    Tensor t = Tensor::empty({N, H, W, C});
    for (int64_t k = 0; k < t.numel(); ++k) t.data<float>()[k] = float(k % 29) - 14.f;
    Var x(t, true);
    Var y = resize_nearest(x, Ho, Wo);
    Tensor seed = Tensor::empty(y.shape());
    for (int64_t k = 0; k < seed.numel(); ++k) seed.data<float>()[k] = float(k % 11) - 5.f;
    std::vector<float> want_dx(std::size_t(t.numel()), 0.f);
    bool same = true;
    for (int64_t n = 0; n < N; ++n)
      for (int64_t oy = 0; oy < Ho; ++oy)
        for (int64_t ox = 0; ox < Wo; ++ox)
          for (int64_t c = 0; c < C; ++c) {
            const int64_t src = ((n * H + oy * H / Ho) * W + ox * W / Wo) * C + c, dst = ((n * Ho + oy) * Wo + ox) * C + c;
            same = same && y.value().data<float>()[dst] == t.data<float>()[src];
            want_dx[std::size_t(src)] += seed.data<float>()[dst];
          }
    CHECK_MESSAGE(same, Ho << "x" << Wo);
    backward(y, seed);
    CHECK_MESSAGE(std::vector<float>(x.grad().data<float>(), x.grad().data<float>() + t.numel()) == want_dx,
                  Ho << "x" << Wo);
  }
}

TEST_CASE("no-grad scopes record nothing and constants get no gradient") {
  Var x(Tensor::from({2}, std::vector<double>{1, 2}), true);
  {
    NoGrad ng;
    Var y = mul(x, x);
    CHECK(!y.requires_grad());
    CHECK(tape_size() == 0);
  }
  Var c = constant(Tensor::from({2}, std::vector<double>{5, 7}));
  Var y = mul(x, stop_gradient(c));
  backward(sum(y));
  CHECK(!c.has_grad());
  CHECK(x.grad().data<double>()[1] == 7);
  CHECK_THROWS_AS(backward(sum(c)), std::invalid_argument);
  CHECK_THROWS_WITH_AS(backward(mul(x, x)), doctest::Contains("loss must be a scalar"), std::invalid_argument);
}

TEST_CASE("parameter arena: views, names, deterministic init") {
  ParamStore ps;
  Var a = ps.create("a.weight", {3, 3, 4, 8}, Init::xavier_normal(36, 72));
  Var b = ps.create("b.weight", {5}, Init::constant(0.5), 1);
  Var rm = ps.create_buffer("bn.running_mean", {5}, Init::zeros());
  CHECK_THROWS_AS(ps.create("a.weight", {1}, Init::zeros()), std::invalid_argument);
  ps.finalize(7);
  CHECK(ps.numel() == 288 + 5 + 5);
  CHECK(ps.trainable_numel() == 293);
  CHECK(a.value().data<float>() == ps.values().data<float>());
  CHECK(b.value().data<float>() == ps.values().data<float>() + 288);
  CHECK(b.value().data<float>()[4] == 0.5f);
  CHECK(!rm.requires_grad());
  // Same seed -> same values; std close to Xavier's sqrt(2/(36+72)).
  ParamStore ps2;
  Var a2 = ps2.create("a.weight", {3, 3, 4, 8}, Init::xavier_normal(36, 72));
  ps2.finalize(7);
  double ss = 0;
  for (int i = 0; i < 288; ++i) {
    CHECK(a2.value().data<float>()[i] == a.value().data<float>()[i]);
    ss += double(a.value().data<float>()[i]) * a.value().data<float>()[i];
  }
  CHECK(std::sqrt(ss / 288) == doctest::Approx(std::sqrt(2.0 / 108)).epsilon(0.15));
  // Gradients land in the arena.
  backward(sum(mul(b, b)));
  CHECK(ps.grads().data<float>()[288] == 1.0f);
  ps.zero_grad();
  CHECK(ps.grads().data<float>()[288] == 0.0f);
}

TEST_CASE("Adam matches the closed-form PyTorch update, per-group learning rates") {
  ParamStore ps(DType::F64);
  Var w = ps.create("w", {2}, Init::constant(1.0), 0);
  Var u = ps.create("u", {1}, Init::constant(-2.0), 1);
  ps.finalize(0);
  Adam opt(ps);
  opt.set_group_lr(0, 0.1);
  opt.set_group_lr(1, 0.01);
  double m = 0, v = 0, theta = 1.0;
  for (int t = 1; t <= 3; ++t) {
    ps.zero_grad();
    backward(add(sum(mul(w, w)), sum(u)));  // dL/dw = 2w, dL/du = 1
    double g = 2 * theta;
    m = 0.9 * m + 0.1 * g;
    v = 0.999 * v + 0.001 * g * g;
    theta -= (0.1 / (1 - std::pow(0.9, t))) * m / (std::sqrt(v) / std::sqrt(1 - std::pow(0.999, t)) + 1e-8);
    opt.step();
    CHECK(w.value().data<double>()[0] == doctest::Approx(theta).epsilon(1e-12));
  }
  // With a constant gradient, Adam moves by ≈ lr per step.
  CHECK(u.value().data<double>()[0] == doctest::Approx(-2.0 - 3 * 0.01).epsilon(1e-6));
  CHECK(opt.steps() == 3);
}
