// The tensor pool's large-block layout (engine/best_fit_ranges.h) against a brute-force model, and the
// pool built on it (engine/allocator.h).
#include <doctest/doctest.h>

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <map>
#include <vector>

#include "engine/allocator.h"
#include "engine/best_fit_ranges.h"
#include "engine/rng.h"
#include "engine/tensor.h"

using namespace mondi;

TEST_CASE("best fit takes the smallest free range that holds a request, and freed neighbours merge") {
  BestFitRanges r;
  CHECK(r.allocate(100) == 0);
  CHECK(r.allocate(50) == 100);
  CHECK(r.allocate(300) == 150);
  CHECK(r.allocate(60) == 450);
  CHECK(r.top() == 510);
  r.release(0, 100);    // free: [0,100)
  r.release(150, 300);  // free: [0,100) [150,450)
  CHECK(r.allocate(80) == 0);     // the 100-byte hole, not the 300-byte one
  CHECK(r.allocate(200) == 150);  // only [150,450) holds 200
  CHECK(r.free_bytes() == 20 + 100);
  r.release(100, 50);  // merges with [80,100); [350,450) stays apart
  CHECK(r.free_ranges() == 2);
  r.release(150, 200);  // everything between 80 and 450 is now one range
  CHECK(r.free_ranges() == 1);
  CHECK(r.free_bytes() == 370);
  CHECK(r.live_end() == 510);
  r.release(450, 60);
  CHECK(r.live_end() == 80);
  CHECK(r.allocate(1000) == 80);  // no range holds it: the top grows from the free range that ends there
  CHECK(r.top() == 1080);
  r.release(80, 1000);
  CHECK_THROWS_AS(r.release(80, 1000), std::logic_error);  // a double release is caught
  CHECK(r.allocate(2000, 1500) == BestFitRanges::npos);    // beyond the limit
  CHECK(r.top() == 1080);
}

TEST_CASE("best fit against a brute-force model: no two blocks overlap, the top follows the layout") {
  Rng rng(7, stream_id("best_fit", 0));
  BestFitRanges r;
  std::map<std::size_t, std::size_t> live;  // offset -> length
  std::size_t draw = 0;
  for (int step = 0; step < 4000; ++step) {
    const bool take = live.empty() || rng.u32(draw++) % 5 < 3;
    if (take) {
      const std::size_t n = 1 + rng.u32(draw++) % 5000;
      // The model: the smallest gap (between blocks, or at the top) that holds n, lowest offset on ties.
      std::size_t best = BestFitRanges::npos, best_len = BestFitRanges::npos, at = 0;
      for (auto [o, l] : live) {
        if (o > at && o - at >= n && o - at < best_len) best = at, best_len = o - at;
        at = o + l;
      }
      if (r.top() > at && r.top() - at >= n && r.top() - at < best_len) best = at, best_len = r.top() - at;
      if (best == BestFitRanges::npos) best = at;  // the top grows from the end of the last block
      const std::size_t off = r.allocate(n);
      REQUIRE(off == best);
      live[off] = n;
    } else {
      auto it = live.begin();
      std::advance(it, rng.u32(draw++) % live.size());
      r.release(it->first, it->second);
      live.erase(it);
    }
    std::size_t at = 0, in_use = 0;
    for (auto [o, l] : live) {
      REQUIRE(o >= at);
      at = o + l;
      in_use += l;
    }
    REQUIRE(r.live_end() == at);
    REQUIRE(r.top() - r.free_bytes() == in_use);
    if (step % 500 == 499) {
      r.shrink_top(0);
      REQUIRE(r.top() == at);
    }
  }
}

TEST_CASE("the high-water mark covers every block of the window, and the top falls to it") {
  BestFitRanges r;
  const std::size_t a = r.allocate(1000);
  r.reset_high_water();
  const std::size_t v = r.allocate(5000);  // a "validation"
  r.release(v, 5000);
  CHECK(r.high_water() == 6000);
  CHECK(r.shrink_top(r.high_water()) == 0);  // this window reached 6000
  r.reset_high_water();
  CHECK(r.high_water() == 1000);
  const std::size_t b = r.allocate(300);
  CHECK(b == 1000);
  r.release(b, 300);
  CHECK(r.shrink_top(r.high_water()) == 6000 - 1300);
  CHECK(r.top() == 1300);
  r.release(a, 1000);
}

TEST_CASE("pool blocks of every size are aligned, hold their bytes, and large ones share the freed space") {
  pool_trim_window();
  std::vector<Tensor> ts;
  for (int64_t n : {int64_t(1), int64_t(15), int64_t(16 << 10), int64_t(16 << 10) + 3, int64_t(1 << 20), int64_t(3 << 20)}) {
    Tensor t = Tensor::empty({n});
    CHECK(reinterpret_cast<uintptr_t>(t.raw()) % kAlign == 0);
    float* p = t.data<float>();
    for (int64_t i = 0; i < n; ++i) p[i] = float(i % 251);
    ts.push_back(t);
  }
  for (auto& t : ts) {
    const float* p = t.data<float>();
    bool same = true;
    for (int64_t i = 0; i < t.numel(); ++i) same = same && p[i] == float(i % 251);
    CHECK(same);
  }
  ts.clear();
  pool_trim_window();
  pool_trim_window();  // a window with nothing live: the region's top falls to what is live
  // The space a freed block of 4 MiB (and 4 KiB, room for red zones under ASan) leaves serves two 2 MiB
  // ones: the pool holds what is live at most, not the peak of every size.
  { Tensor big = Tensor::empty({(int64_t(1) << 20) + 1024}); }
  const auto s1 = pool_stats();
  {
    Tensor a = Tensor::empty({int64_t(1) << 19}), b = Tensor::empty({int64_t(1) << 19});
    CHECK(a.raw() != b.raw());
  }
  const auto s2 = pool_stats();
  CHECK(s2.fresh_allocs == s1.fresh_allocs);
  CHECK(s2.bytes_live + s2.bytes_cached == s1.bytes_live + s1.bytes_cached);
  CHECK(s2.bytes_live == s1.bytes_live);
}
