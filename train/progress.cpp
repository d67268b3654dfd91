#include "train/progress.h"

#include <unistd.h>

#include <cmath>
#include <cstdio>

namespace mondi::train {

Progress::Progress(std::string label, int64_t total, double log_every_s)
    : label_(std::move(label)), total_(total), log_every_s_(log_every_s), tty_(isatty(2)),
      t0_(std::chrono::steady_clock::now()) {}

double Progress::elapsed_s() const {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0_).count();
}

std::string Progress::format_duration(double s) {
  if (!std::isfinite(s) || s < 0) return "?";
  char buf[32];
  if (s < 60) std::snprintf(buf, sizeof buf, "%.1fs", s);
  else if (s < 3600) std::snprintf(buf, sizeof buf, "%dm%02ds", int(s) / 60, int(s) % 60);
  else std::snprintf(buf, sizeof buf, "%dh%02dm", int(s) / 3600, (int(s) % 3600) / 60);
  return buf;
}

void Progress::print(int64_t done, const std::string& extra, bool final) {
  if (start_done_ < 0) start_done_ = done;
  const double t = elapsed_s();
  const double rate = t > 0 ? double(done - start_done_) / t : 0.0;
  const double eta = rate > 0 ? double(total_ - done) / rate : NAN;
  char buf[256];
  std::snprintf(buf, sizeof buf, "%s %lld/%lld %5.1f%% %.2f it/s ETA %s", label_.c_str(), (long long)done,
                (long long)total_, total_ > 0 ? 100.0 * double(done) / double(total_) : 100.0, rate,
                final ? "0s" : format_duration(eta).c_str());
  if (tty_) std::fprintf(stderr, "\r\033[K%s %s%s", buf, extra.c_str(), final ? "\n" : "");
  else std::fprintf(stderr, "%s %s\n", buf, extra.c_str());
  std::fflush(stderr);
  last_print_ = t;
}

void Progress::update(int64_t done, const std::string& extra) {
  if (start_done_ < 0) start_done_ = done > 0 ? done - 1 : 0;
  const double t = elapsed_s();
  if (tty_ ? t - last_print_ >= 0.2 : t - last_print_ >= log_every_s_) print(done, extra, false);
}

void Progress::finish(const std::string& extra) { print(total_, extra, true); }

}  // namespace mondi::train
