// Photometric and pooling kernel benchmarks at the training shapes: images 8×448×576×3 (VOID crop,
// batch 8) and sparse depth 8×448×576×1 (≈5 % non-zero) for the S2D pools with windows 15 and 29.
// Counters (wall-clock): "Mpix/s" output pixels per second, "GB/s" the minimal traffic listed per
// benchmark divided by the time (read-modify-write outputs counted twice), "of_triad" that bandwidth as a
// fraction of the STREAM triad a[i] = b[i] + s·c[i] (3 × 64 MiB, all threads, best of 10, 12 bytes per
// element) measured by BM_stream_triad in this same program. *_ref rows time the plain reference
// kernels on ONE image (448×576), so their Mpix/s compares per pixel with the fast rows.
// "Time" is wall clock, "CPU" the process CPU time of all threads (less sensitive to other load on the
// shared machine; with 2 busy threads CPU ≈ 2 × Time on an idle machine).
//   run: build-photometric/bench/bench_photometric --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>
#include <omp.h>

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <vector>

#include "bench/bench_common.h"
#include "engine/rng.h"
#include "kernels/photometric.h"
#include "kernels/pool.h"
#include "kernels/ssim.h"
#include "tests/cases/photometric_cases.h"
#include "tests/cases/pool_cases.h"

using namespace mondi;
using namespace mondi::kernels;

namespace {

// The kPhotometricBench case of tests/cases/photometric_cases.h.
constexpr cases::ImageCase kCase = cases::first_with(cases::kPhotometricCases, cases::kPhotometricBench);
static_assert(kCase.N > 0, "one bench case");
constexpr int N = kCase.N, H = kCase.H, W = kCase.W, C = kCase.C;
constexpr int64_t P = int64_t(N) * H * W, E = P * C;

std::vector<float> uniform(int64_t n, uint64_t seed, float lo, float hi) {
  std::vector<float> v(n);
  Rng rng(seed, stream_id("bench-photometric"));
#pragma omp parallel for schedule(static)
  for (int64_t i = 0; i < n; ++i) v[i] = float(rng.uniform(uint64_t(i), lo, hi));
  return v;
}

struct Data {
  std::vector<float> x = uniform(E, 1, 0, 1), y = uniform(E, 2, 0, 1), ds = uniform(P, 3, -1, 1);
  std::vector<float> s = std::vector<float>(P), dx = std::vector<float>(E), dy = std::vector<float>(E);
  std::vector<float> z = std::vector<float>(P), valid = std::vector<float>(P), pooled = std::vector<float>(P);
  std::vector<float> dz = std::vector<float>(P), dpool = uniform(P, 4, -1, 1), depth = uniform(P, 5, 0.2f, 8);
  std::vector<int32_t> arg = std::vector<int32_t>(P);
  Data() {
    // y correlated with x like a reconstruction; z ≈ 5 % VIO-like points.
    auto keep = uniform(P, 6, 0, 1);
#pragma omp parallel for schedule(static)
    for (int64_t i = 0; i < E; ++i) y[i] = 0.7f * x[i] + 0.3f * y[i];
#pragma omp parallel for schedule(static)
    for (int64_t i = 0; i < P; ++i) {
      z[i] = keep[i] < 0.05f ? depth[i] : 0.0f;
      valid[i] = z[i] > 0 ? 1.0f : 0.0f;
    }
  }
};

Data& data() {
  static Data d;
  return d;
}

using mondi::bench::triad_bytes_per_second;

// Wall-clock rate counters for `pixels` outputs and `bytes` of minimal traffic per iteration.
void rates(benchmark::State& state, double pixels, double bytes) {
  const double triad = triad_bytes_per_second();
  state.counters["Mpix/s"] = benchmark::Counter(pixels * 1e-6, benchmark::Counter::kIsIterationInvariantRate);
  state.counters["GB/s"] = benchmark::Counter(bytes * 1e-9, benchmark::Counter::kIsIterationInvariantRate);
  state.counters["of_triad"] = benchmark::Counter(bytes / triad, benchmark::Counter::kIsIterationInvariantRate);
}

void BM_stream_triad(benchmark::State& state) {
  const int64_t n = int64_t(1) << 24;
  std::vector<float> a(n), b(n, 1.0f), c(n, 2.0f);
  for (auto _ : state) {
#pragma omp parallel for schedule(static)
    for (int64_t i = 0; i < n; ++i) a[i] = b[i] + 0.5f * c[i];
    benchmark::DoNotOptimize(a.data());
  }
  rates(state, 0, 12.0 * double(n));
  state.counters["best_GB/s"] = triad_bytes_per_second() / 1e9;
}

// SSIM: forward reads x, y and writes s; backward reads x, y, ds and read-modify-writes dx, dy.
void BM_ssim_forward(benchmark::State& state) {
  Data& d = data();
  for (auto _ : state) ssim_residual_forward(N, H, W, C, d.x.data(), d.y.data(), d.s.data());
  rates(state, P, 4.0 * (2 * E + P));
}

void BM_ssim_forward_backward(benchmark::State& state) {
  Data& d = data();
  for (auto _ : state) {
    ssim_residual_forward(N, H, W, C, d.x.data(), d.y.data(), d.s.data());
    ssim_residual_backward(N, H, W, C, d.x.data(), d.y.data(), d.ds.data(), d.dx.data(), d.dy.data());
  }
  rates(state, P, 4.0 * (2 * E + P) + 4.0 * (2 * E + P + 4 * E));
}

void BM_ssim_forward_backward_ref(benchmark::State& state) {
  Data& d = data();
  const int64_t p1 = int64_t(H) * W;
  for (auto _ : state) {
    ssim_residual_forward_ref(1, H, W, C, d.x.data(), d.y.data(), d.s.data());
    ssim_residual_backward_ref(1, H, W, C, d.x.data(), d.y.data(), d.ds.data(), d.dx.data(), d.dy.data());
  }
  rates(state, double(p1), 4.0 * (2 * 3 * p1 + p1) + 4.0 * (2 * 3 * p1 + p1 + 4 * 3 * p1));
}

// Colour L1: reads both images, writes c; backward reads images and dc, read-modify-writes da, db.
void BM_color_l1_forward_backward(benchmark::State& state) {
  Data& d = data();
  for (auto _ : state) {
    color_l1_forward(P, C, d.x.data(), d.y.data(), d.s.data());
    color_l1_backward(P, C, d.x.data(), d.y.data(), d.ds.data(), d.dx.data(), d.dy.data());
  }
  rates(state, P, 4.0 * (2 * E + P) + 4.0 * (2 * E + P + 4 * E));
}

// Smoothness: reads depth and image (forward), the same plus read-modify-write of dd (backward).
void BM_smoothness_forward_backward(benchmark::State& state) {
  Data& d = data();
  for (auto _ : state) {
    benchmark::DoNotOptimize(smoothness_forward(N, H, W, C, d.depth.data(), d.x.data(), nullptr));
    smoothness_backward(N, H, W, C, d.depth.data(), d.x.data(), nullptr, 1.0, d.dz.data());
  }
  rates(state, P, 4.0 * (P + E) + 4.0 * (P + E + 2 * P));
}

void BM_sparse_l1_forward_backward(benchmark::State& state) {
  Data& d = data();
  for (auto _ : state) {
    benchmark::DoNotOptimize(sparse_l1_forward(N, H * W, d.depth.data(), d.z.data(), d.valid.data()));
    sparse_l1_backward(N, H * W, d.depth.data(), d.z.data(), d.valid.data(), 1.0, d.dz.data());
  }
  rates(state, P, 4.0 * 3 * P + 4.0 * 5 * P);
}

// Pools: forward reads x and writes y (+ the int32 source index when `with_arg`); backward reads arg
// and dy and read-modify-writes dx.
void BM_pool_forward(benchmark::State& state) {
  Data& d = data();
  const int s = int(state.range(0));
  const auto kind = state.range(1) ? PoolKind::MinNonZero : PoolKind::Max;
  const bool with_arg = state.range(2);
  for (auto _ : state) pool2d_forward(kind, N, H, W, 1, s, d.z.data(), d.pooled.data(), with_arg ? d.arg.data() : nullptr);
  rates(state, P, 4.0 * (2 + (with_arg ? 1 : 0)) * P);
}

void BM_pool_forward_backward(benchmark::State& state) {
  Data& d = data();
  const int s = int(state.range(0));
  const auto kind = state.range(1) ? PoolKind::MinNonZero : PoolKind::Max;
  for (auto _ : state) {
    pool2d_forward(kind, N, H, W, 1, s, d.z.data(), d.pooled.data(), d.arg.data());
    pool2d_backward(N, H, W, 1, s, d.arg.data(), d.dpool.data(), d.dz.data());
  }
  rates(state, P, 4.0 * 3 * P + 4.0 * 4 * P);
}

void BM_pool_backward(benchmark::State& state) {
  Data& d = data();
  const int s = int(state.range(0));
  pool2d_forward(PoolKind::Max, N, H, W, 1, s, d.z.data(), d.pooled.data(), d.arg.data());
  for (auto _ : state) pool2d_backward(N, H, W, 1, s, d.arg.data(), d.dpool.data(), d.dz.data());
  rates(state, P, 4.0 * 4 * P);
}

void BM_pool_forward_ref(benchmark::State& state) {
  Data& d = data();
  const int s = int(state.range(0));
  for (auto _ : state) pool2d_forward_ref(PoolKind::Max, 1, H, W, 1, s, d.z.data(), d.pooled.data(), d.arg.data());
  rates(state, double(H) * W, 4.0 * 3 * H * W);
}

}  // namespace

BENCHMARK(BM_stream_triad)->MeasureProcessCPUTime()->UseRealTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_ssim_forward)->MeasureProcessCPUTime()->UseRealTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_ssim_forward_backward)->MeasureProcessCPUTime()->UseRealTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_ssim_forward_backward_ref)->MeasureProcessCPUTime()->UseRealTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_color_l1_forward_backward)->MeasureProcessCPUTime()->UseRealTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_smoothness_forward_backward)->MeasureProcessCPUTime()->UseRealTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_sparse_l1_forward_backward)->MeasureProcessCPUTime()->UseRealTime()->Unit(benchmark::kMillisecond);
// Args: window (kPoolBenchWindows of tests/cases/pool_cases.h), kind (0 max, 1 min over non-zero),
// with source indices.
void pool_args(benchmark::internal::Benchmark* b) {
  b->ArgNames({"s", "min", "arg"});
  for (int kind : {0, 1})
    for (int arg : {0, 1})
      if (kind == 0 || arg == 0)
        for (int s : cases::kPoolBenchWindows) b->Args({s, kind, arg});
}
void pool_backward_args(benchmark::internal::Benchmark* b) {
  b->ArgNames({"s", "min"});
  for (int kind : {0, 1})
    for (int s : cases::kPoolBenchWindows) b->Args({s, kind});
}
BENCHMARK(BM_pool_forward)->Apply(pool_args)->MeasureProcessCPUTime()->UseRealTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_pool_forward_backward)
    ->Apply(pool_backward_args)
    ->MeasureProcessCPUTime()
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond);
void pool_window_args(benchmark::internal::Benchmark* b) {
  b->ArgNames({"s"});
  for (int s : cases::kPoolBenchWindows) b->Arg(s);
}
BENCHMARK(BM_pool_backward)->Apply(pool_window_args)->MeasureProcessCPUTime()->UseRealTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_pool_forward_ref)
    ->Apply(pool_window_args)
    ->MeasureProcessCPUTime()
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond);

BENCHMARK_MAIN();
