#pragma once
// An opt-in wall-clock profile of the ops, by name and phase (forward or backward).
//
// A ProfileScope charges its *exclusive* time to its (name, phase): its wall time minus that of the
// scopes opened inside it on the same thread, so nested scopes (a kernel inside an op, an op built
// from other ops) never count twice and the totals add up to the time spent inside outermost scopes.
// A scope may also carry the FLOPs of its work (2 per multiply-add), from which a report derives a rate,
// and a detail (a convolution's shape) that splits its name's totals further.
// Profiling is off by default; a scope then costs one relaxed atomic load. Scopes are meant for the
// thread that runs the ops (the kernels parallelise inside them), not for OpenMP worker threads.
#include <cstdint>
#include <string>
#include <vector>

namespace mondi {

enum class ProfilePhase : std::uint8_t { Forward, Backward };

void set_op_profiling(bool on);
bool op_profiling();

class ProfileScope {
 public:
  // `name` and `detail` must outlive the profile (string literals, op names of the tape, or
  // profile_intern results); a null detail is the empty one.
  explicit ProfileScope(const char* name, ProfilePhase phase = ProfilePhase::Forward, double flops = 0.0,
                        const char* detail = nullptr);
  ~ProfileScope();
  ProfileScope(const ProfileScope&) = delete;
  ProfileScope& operator=(const ProfileScope&) = delete;

 private:
  const char* name_;
  const char* detail_;
  ProfilePhase phase_;
  bool on_;
  double flops_;
  std::int64_t start_ns_ = 0, child_ns_ = 0;
  ProfileScope* parent_ = nullptr;
};

struct ProfileEntry {
  std::string name;
  std::string detail;
  ProfilePhase phase;
  std::int64_t calls = 0;
  double seconds = 0.0;  // exclusive wall time
  double flops = 0.0;
};

// A copy of `text` that lives as long as the program (equal texts share one copy), for scope details
// built at run time.
const char* profile_intern(const std::string& text);

// The totals since the last call (or since profiling was switched on), sorted by name, detail, then
// phase; resets them.
std::vector<ProfileEntry> take_op_profile();

const char* phase_name(ProfilePhase p);

}  // namespace mondi
