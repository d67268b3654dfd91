#include "engine/op_profile.h"

#include <atomic>
#include <chrono>
#include <map>
#include <mutex>
#include <utility>

namespace mondi {

namespace {

std::atomic<bool> g_on{false};
thread_local ProfileScope* g_top = nullptr;

struct Totals {
  std::int64_t calls = 0, ns = 0;
  double flops = 0.0;
};

struct Profile {
  std::mutex mu;
  // Keyed by the name's address: the names are literals or tape op names, so this is cheap; entries of
  // equal text under different addresses are merged when taken.
  std::map<std::pair<const char*, ProfilePhase>, Totals> totals;
};

Profile& profile() {
  static Profile* p = new Profile;  // leaked on purpose: scopes may close during static destruction
  return *p;
}

std::int64_t now_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

}  // namespace

void set_op_profiling(bool on) { g_on.store(on, std::memory_order_relaxed); }
bool op_profiling() { return g_on.load(std::memory_order_relaxed); }

const char* phase_name(ProfilePhase p) { return p == ProfilePhase::Forward ? "forward" : "backward"; }

ProfileScope::ProfileScope(const char* name, ProfilePhase phase, double flops)
    : name_(name), phase_(phase), on_(op_profiling()), flops_(flops) {
  if (!on_) return;
  parent_ = g_top;
  g_top = this;
  start_ns_ = now_ns();
}

ProfileScope::~ProfileScope() {
  if (!on_) return;
  const std::int64_t elapsed = now_ns() - start_ns_;
  g_top = parent_;
  if (parent_) parent_->child_ns_ += elapsed;
  Profile& P = profile();
  std::lock_guard<std::mutex> lk(P.mu);
  Totals& t = P.totals[{name_, phase_}];
  ++t.calls;
  t.ns += elapsed - child_ns_;
  t.flops += flops_;
}

std::vector<ProfileEntry> take_op_profile() {
  Profile& P = profile();
  std::map<std::pair<std::string, ProfilePhase>, Totals> merged;
  {
    std::lock_guard<std::mutex> lk(P.mu);
    for (const auto& [key, t] : P.totals) {
      Totals& m = merged[{std::string(key.first), key.second}];
      m.calls += t.calls;
      m.ns += t.ns;
      m.flops += t.flops;
    }
    P.totals.clear();
  }
  std::vector<ProfileEntry> out;
  out.reserve(merged.size());
  for (const auto& [key, t] : merged) out.push_back({key.first, key.second, t.calls, double(t.ns) * 1e-9, t.flops});
  return out;
}

}  // namespace mondi
