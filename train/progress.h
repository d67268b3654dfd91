#pragma once
// A progress line for long work on stderr: "label  123/1000  12.3%  4.56 it/s  ETA 3m12s  <extra>".
// On a terminal it redraws one line; otherwise (logs, CI) it prints a line at most every
// `log_every_s` seconds and at the end.
#include <chrono>
#include <cstdint>
#include <string>

namespace mondi::train {

class Progress {
 public:
  Progress(std::string label, int64_t total, double log_every_s = 10.0);
  void update(int64_t done, const std::string& extra = {});
  void finish(const std::string& extra = {});
  double elapsed_s() const;
  static std::string format_duration(double seconds);  // 3h02m, 4m05s, 12.3s

 private:
  void print(int64_t done, const std::string& extra, bool final);
  std::string label_;
  int64_t total_, start_done_ = -1;
  double log_every_s_, last_print_ = -1e9;
  bool tty_;
  std::chrono::steady_clock::time_point t0_;
};

}  // namespace mondi::train
