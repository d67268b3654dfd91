// The op profile (engine/op_profile.h): exclusive times of nested scopes, call and FLOP counts, the
// names and shape details the convolution uses for its passes, and nothing recorded while profiling is off.
#include <doctest/doctest.h>

#include <chrono>
#include <map>
#include <string>
#include <thread>

#include "engine/op_profile.h"
#include "engine/ops.h"

using namespace mondi;

namespace {

// Entries by "name/phase", their details merged.
std::map<std::string, ProfileEntry> by_key(const std::vector<ProfileEntry>& v) {
  std::map<std::string, ProfileEntry> m;
  for (const ProfileEntry& e : v) {
    ProfileEntry& t = m[e.name + "/" + phase_name(e.phase)];
    t.name = e.name, t.phase = e.phase;
    t.calls += e.calls, t.seconds += e.seconds, t.flops += e.flops;
  }
  return m;
}

void busy(std::chrono::milliseconds d) { std::this_thread::sleep_for(d); }

struct Profiling {
  Profiling() {
    set_op_profiling(true);
    take_op_profile();
  }
  ~Profiling() { set_op_profiling(false); }
};

}  // namespace

TEST_CASE("a nested scope's time is charged to it alone, and the parent keeps the rest") {
  Profiling on;
  const auto t0 = std::chrono::steady_clock::now();
  {
    const ProfileScope outer("outer");
    busy(std::chrono::milliseconds(30));
    for (int i = 0; i < 2; ++i) {
      const ProfileScope inner("inner", ProfilePhase::Backward, 100.0);
      busy(std::chrono::milliseconds(20));
    }
  }
  const double total = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  auto m = by_key(take_op_profile());
  REQUIRE(m.size() == 2);
  CHECK(m["outer/forward"].calls == 1);
  CHECK(m["inner/backward"].calls == 2);
  CHECK(m["inner/backward"].flops == 200.0);
  CHECK(m["outer/forward"].flops == 0.0);
  // Sleeps last at least as long as asked; the outer scope's own part excludes the 40 ms inside, so the
  // two add up to no more than the block's wall time.
  CHECK(m["inner/backward"].seconds >= 0.040);
  CHECK(m["outer/forward"].seconds >= 0.030);
  CHECK(m["outer/forward"].seconds <= total - 0.040);
  CHECK(m["outer/forward"].seconds + m["inner/backward"].seconds <= total);
  CHECK(take_op_profile().empty());  // taking resets
}

TEST_CASE("equal names at different addresses are merged; nothing is kept while profiling is off") {
  {
    Profiling on;
    const std::string a = "same", b = "same";
    { const ProfileScope s(a.c_str()); }
    { const ProfileScope s(b.c_str()); }
    auto v = take_op_profile();
    REQUIRE(v.size() == 1);
    CHECK(v[0].calls == 2);
  }
  { const ProfileScope s("while_off"); }
  CHECK(take_op_profile().empty());
}

TEST_CASE("a convolution's forward and both backward passes are timed under their kernel class, with 2 FLOPs a MAC") {
  Profiling on;
  Var x(Tensor::full({1, 5, 6, 4}, 0.5), true), w(Tensor::full({3, 3, 4, 8}, 0.25), true);
  Var w1(Tensor::full({1, 1, 8, 2}, 0.5), true);
  Var y = conv2d(conv2d(x, w, {1, 1, 1}), w1, {1, 0, 1});
  backward(sum(y));
  auto m = by_key(take_op_profile());
  const double macs3 = 1.0 * 5 * 6 * 8 * 9 * 4, macs1 = 1.0 * 5 * 6 * 2 * 8;
  for (const char* pass : {"backward_data", "backward_weights"}) {
    CHECK(m.at(std::string("conv3x3.") + pass + "/backward").flops == 2 * macs3);
    CHECK(m.at(std::string("conv1x1.") + pass + "/backward").flops == 2 * macs1);
  }
  CHECK(m.at("conv3x3.forward/forward").flops == 2 * macs3);
  CHECK(m.at("conv1x1.forward/forward").calls == 1);
  CHECK(m.count("conv2d/backward") == 1);  // the record itself, around its kernels
  CHECK(m.count("sum/forward") == 1);
  CHECK(m.count("sum/backward") == 1);
}

TEST_CASE("convolutions of different shapes are kept apart by their detail, equal shapes merged") {
  Profiling on;
  Var x(Tensor::full({2, 5, 6, 4}, 0.5)), w(Tensor::full({3, 3, 4, 8}, 0.25));
  conv2d(x, w, {1, 1, 1});
  conv2d(x, w, {1, 1, 1});
  conv2d(x, w, {2, 1, 1});
  Var wd(Tensor::full({5, 5, 1, 4}, 0.25));
  conv2d(x, wd, {1, 2, 4});
  std::map<std::string, ProfileEntry> m;
  for (const ProfileEntry& e : take_op_profile()) m[e.name + " " + e.detail] = e;
  REQUIRE(m.size() == 3);
  CHECK(m.at("conv3x3.forward 2x5x6 4>8 s1").calls == 2);
  CHECK(m.at("conv3x3.forward 2x5x6 4>8 s2").calls == 1);
  CHECK(m.at("depthwise.forward 2x5x6 4>4 s1 k5x5 g4").calls == 1);
  // Equal texts share one interned copy.
  CHECK(profile_intern("a b") == profile_intern(std::string("a ") + "b"));
}
