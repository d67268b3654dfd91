#pragma once
// Shared measurements for the benchmark programs: the machine's streaming bandwidth (STREAM triad,
// a[i] = b[i] + s·c[i] over 3 × 64 MiB, best of 10, all OpenMP threads) and the process CPU time
// (all threads), which stays meaningful when the machine is shared.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <ctime>
#include <vector>

namespace mondi::bench {

inline double triad_bytes_per_second() {
  static const double best = [] {
    const int64_t n = int64_t(1) << 24;
    std::vector<float> a(n), b(n, 1.0f), c(n, 2.0f);
    double top = 0;
    for (int rep = 0; rep < 10; ++rep) {
      const auto t0 = std::chrono::steady_clock::now();
#pragma omp parallel for schedule(static)
      for (int64_t i = 0; i < n; ++i) a[i] = b[i] + 0.5f * c[i];
      const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      benchmark::DoNotOptimize(a.data());
      top = std::max(top, 12.0 * double(n) / s);
    }
    return top;
  }();
  return best;
}

inline double process_cpu_seconds() {
  timespec ts;
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return double(ts.tv_sec) + 1e-9 * double(ts.tv_nsec);
}

}  // namespace mondi::bench
