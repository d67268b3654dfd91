#include "engine/op_profile.h"

#include <atomic>
#include <chrono>
#include <map>
#include <mutex>
#include <set>
#include <tuple>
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
  // Keyed by the addresses of name and detail: they are literals, tape op names or interned, so this is
  // cheap; entries of equal text under different addresses are merged when taken.
  std::map<std::tuple<const char*, const char*, ProfilePhase>, Totals> totals;
  std::set<std::string> interned;  // node-based: an element's c_str() stays put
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

const char* profile_intern(const std::string& text) {
  Profile& P = profile();
  std::lock_guard<std::mutex> lk(P.mu);
  return P.interned.insert(text).first->c_str();
}

ProfileScope::ProfileScope(const char* name, ProfilePhase phase, double flops, const char* detail)
    : name_(name), detail_(detail ? detail : ""), phase_(phase), on_(op_profiling()), flops_(flops) {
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
  Totals& t = P.totals[{name_, detail_, phase_}];
  ++t.calls;
  t.ns += elapsed - child_ns_;
  t.flops += flops_;
}

std::vector<ProfileEntry> take_op_profile() {
  Profile& P = profile();
  std::map<std::tuple<std::string, std::string, ProfilePhase>, Totals> merged;
  {
    std::lock_guard<std::mutex> lk(P.mu);
    for (const auto& [key, t] : P.totals) {
      Totals& m = merged[{std::get<0>(key), std::get<1>(key), std::get<2>(key)}];
      m.calls += t.calls;
      m.ns += t.ns;
      m.flops += t.flops;
    }
    P.totals.clear();
  }
  std::vector<ProfileEntry> out;
  out.reserve(merged.size());
  for (const auto& [key, t] : merged)
    out.push_back({std::get<0>(key), std::get<1>(key), std::get<2>(key), t.calls, double(t.ns) * 1e-9, t.flops});
  return out;
}

}  // namespace mondi
