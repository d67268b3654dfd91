#include <doctest/doctest.h>

#include <cstdint>
#include <filesystem>

#include "data_fixture.h"
#include "engine/allocator.h"
#include "engine/npy.h"
#include "engine/rng.h"
#include "engine/tensor.h"

using namespace mondi;

TEST_CASE("tensor storage is 64-byte aligned and shape checks name the op") {
  Tensor t = Tensor::zeros({2, 3, 5, 7});
  CHECK(reinterpret_cast<uintptr_t>(t.raw()) % 64 == 0);
  CHECK(t.numel() == 210);
  CHECK(t.dim(-1) == 7);
  CHECK_THROWS_WITH_AS(check_shape(t, {2, 3, 5, 8}, "conv2d input"),
                       "conv2d input: expected shape [2,3,5,8], got [2,3,5,7]", std::invalid_argument);
  CHECK_THROWS_AS(t.reshape({3, 3}), std::invalid_argument);
  CHECK_THROWS_AS(t.data<double>(), std::invalid_argument);
}

TEST_CASE("caching allocator reuses freed blocks") {
  auto before = pool_stats();
  { Tensor a = Tensor::empty({1000, 37}); }
  { Tensor b = Tensor::empty({1000, 37}); }
  auto after = pool_stats();
  CHECK(after.reused_allocs >= before.reused_allocs + 1);
}

TEST_CASE("pool_trim_window frees what the last window did not need, and keeps what it reused") {
  pool_trim_window();
  const auto step = [] {  // a "training step": the same shapes every time
    Tensor a = Tensor::empty({512, 1024}), b = Tensor::empty({256, 1024});
    Tensor c = Tensor::empty({512, 1024});
  };
  step();
  pool_trim_window();
  const std::size_t steady = pool_stats().bytes_cached;
  {  // a "validation": a larger shape, once
    Tensor v = Tensor::empty({3000, 1000});
    step();
  }
  pool_trim_window();  // the window that held the validation keeps its blocks
  const auto fresh_before = pool_stats().fresh_allocs;
  step();
  const std::size_t freed = pool_trim_window();  // this window needed none of the validation's
  CHECK(freed >= std::size_t(3000) * 1000 * 4);
  CHECK(pool_stats().bytes_cached == steady);
  step();
  CHECK(pool_stats().fresh_allocs == fresh_before);  // steady steps never allocate afresh
  CHECK(pool_trim_window() == 0);
}

TEST_CASE("philox is a pure function of (seed, stream, index)") {
  Rng a(42, stream_id("init", 3)), b(42, stream_id("init", 3)), c(43, stream_id("init", 3));
  CHECK(a.u32(7) == b.u32(7));
  CHECK(a.u32(7) != c.u32(7));
  CHECK(a.u32(7) != a.u32(8));
  // Known-answer test from the Random123 distribution (philox4x32-10, zero counter and key).
  auto z = philox4x32({0, 0, 0, 0}, {0, 0});
  CHECK(z[0] == 0x6627e8d5u);
  CHECK(z[1] == 0xe169c58du);
  CHECK(z[2] == 0xbc57ac4cu);
  CHECK(z[3] == 0x9b00dbd8u);
  double mean = 0, var = 0;
  const int n = 20000;
  for (int i = 0; i < n; ++i) {
    double x = a.normal(i);
    mean += x;
    var += x * x;
  }
  mean /= n;
  var = var / n - mean * mean;
  CHECK(std::abs(mean) < 0.03);
  CHECK(std::abs(var - 1.0) < 0.05);
  for (int i = 0; i < 1000; ++i) CHECK(a.below(i, 7) < 7);
}

TEST_CASE("npy round trip and clear errors") {
  static const data::testing::ScratchFolder scratch("test_npy");
  const auto& dir = scratch.path;
  Tensor t = Tensor::from({2, 3}, std::vector<float>{1, 2, 3, 4, 5, 6.5f});
  save_npy((dir / "a.npy").string(), t);
  Tensor u = load_npy((dir / "a.npy").string());
  CHECK(u.shape() == Shape{2, 3});
  CHECK(u.at({1, 2}) == 6.5);
  CHECK_THROWS_WITH_AS(load_npy((dir / "missing.npy").string()), doctest::Contains("missing.npy: file not found"),
                       std::runtime_error);
}
