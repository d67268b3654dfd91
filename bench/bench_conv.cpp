// Convolution and SGEMM kernel benchmarks at the KBNet shapes of a 448×576 batch-8 VOID crop.
// Prints the machine's FP32 FMA peak first (independent accumulator chains; per core from thread CPU time,
// and the 2-thread wall-clock rate). The machine is shared, so kernels are timed in process CPU time
// (all threads): counter "GFLOPS" is FLOP per CPU-second (2 FLOP per multiply-add), i.e. per core,
// "pct_peak" its percentage of the per-core peak, and "GFLOPS_wall" the wall-clock rate of the run.
#include <benchmark/benchmark.h>
#include <omp.h>
#include <xsimd/xsimd.hpp>

#include <time.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cstdio>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "tests/cases/conv_cases.h"
#include "tests/cases/gemm_cases.h"
#include "kernels/conv2d.h"
#include "kernels/gemm.h"
#include "kernels/simd_fma.h"

using namespace mondi::kernels;

namespace {

using vfloat = xsimd::batch<float>;
constexpr int kChains = 24;  // independent FMA chains per thread (covers latency × pipes)

// One thread's FMA loop: kChains accumulators, `iters` rounds; returns FLOPs done.
double fma_loop(long iters) {
  vfloat acc[kChains];
  for (int i = 0; i < kChains; ++i) acc[i] = vfloat(float(i) * 1e-3f);
  const vfloat a(0.999999f), b(1e-7f);
  for (long it = 0; it < iters; ++it) {
#pragma GCC unroll 24
    for (int i = 0; i < kChains; ++i) {
      acc[i] = fmadd(acc[i], a, b);
      typename vfloat::register_type r = acc[i];
      asm volatile("" : "+v"(r));  // keeps every chain live and in a register
      acc[i] = r;
    }
  }
  vfloat s(0.f);
  for (int i = 0; i < kChains; ++i) s += acc[i];
  benchmark::DoNotOptimize(s);
  return 2.0 * vfloat::size * kChains * double(iters);
}

double thread_cpu_seconds() {
  timespec ts;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return double(ts.tv_sec) + 1e-9 * double(ts.tv_nsec);
}

struct Peak { double per_core = 0, wall = 0; };  // FLOP/s

// Best of several runs of `threads` threads each running fma_loop.
Peak measure_peak(int threads) {
  const long iters = 4'000'000;
  Peak best;
  for (int rep = 0; rep < 7; ++rep) {
    auto t0 = std::chrono::steady_clock::now();
    double flops = 0, core = 0;
#pragma omp parallel num_threads(threads) reduction(+ : flops, core)
    {
      const double c0 = thread_cpu_seconds();
      const double f = fma_loop(iters);
      flops += f;
      core += f / (thread_cpu_seconds() - c0) / threads;
    }
    double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    best.per_core = std::max(best.per_core, core);
    best.wall = std::max(best.wall, flops / s);
  }
  return best;
}

double g_core_peak = 0;  // FLOP per CPU-second of one core

void set_counters(benchmark::State& st, double flops_per_iter, double wall_seconds) {
  const double f = flops_per_iter * double(st.iterations());
  st.counters["GFLOPS"] = benchmark::Counter(f / 1e9, benchmark::Counter::kIsRate);
  st.counters["pct_peak"] = benchmark::Counter(f / g_core_peak * 100.0, benchmark::Counter::kIsRate);
  st.counters["GFLOPS_wall"] = f / wall_seconds / 1e9;
}

struct WallTimer {
  std::chrono::steady_clock::time_point t0 = std::chrono::steady_clock::now();
  double seconds() const { return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(); }
};

void BM_fma_peak(benchmark::State& st) {
  const int threads = int(st.range(0));
  double flops = 0;
  WallTimer t;
  for (auto _ : st) {
#pragma omp parallel num_threads(threads) reduction(+ : flops)
    flops += fma_loop(1'000'000);
  }
  st.counters["GFLOPS"] = benchmark::Counter(flops / 1e9, benchmark::Counter::kIsRate);
  st.counters["GFLOPS_wall"] = flops / t.seconds() / 1e9;
}

// Buffers filled once per size and kept (first touches are not part of any timing).
float* buffer(const std::string& key, size_t n) {
  static std::map<std::string, std::vector<float>> bufs;
  auto& v = bufs[key];
  if (v.size() < n) {
    v.assign(n, 0.f);
    for (size_t i = 0; i < n; ++i) v[i] = float((i * 2654435761u) % 1000) * 1e-3f - 0.5f;
  }
  return v.data();
}

void BM_sgemm(benchmark::State& st) {
  const int M = int(st.range(0)), N = int(st.range(1)), K = int(st.range(2));
  float* A = buffer("gA", size_t(M) * K);
  float* B = buffer("gB", size_t(K) * N);
  float* C = buffer("gC", size_t(M) * N);
  WallTimer t;
  for (auto _ : st) {
    sgemm(M, N, K, A, K, B, N, C, N, false);
    benchmark::ClobberMemory();
  }
  set_counters(st, 2.0 * M * N * K, t.seconds());
}

// BWD_DATA adds into dx (a second gradient of the input); BWD_DATA_FRESH writes it (the first one, as a
// training step runs most backward-data passes).
enum Pass { FWD, BWD_DATA, BWD_W, BWD_DATA_FRESH };

void run_conv(benchmark::State& st, ConvGeom g, Pass pass) {
  float* x = buffer("x", g.x_size());
  float* w = buffer("w", g.w_size());
  float* y = buffer("y", g.y_size());
  float* dx = buffer("dx", g.x_size());
  float* dw = buffer("dw", g.w_size());
  WallTimer t;
  for (auto _ : st) {
    if (pass == FWD) conv2d_forward(g, x, w, y);
    if (pass == BWD_DATA) conv2d_backward_data(g, y, w, dx);
    if (pass == BWD_W) conv2d_backward_weights(g, x, y, dw);
    if (pass == BWD_DATA_FRESH) conv2d_backward_data(g, y, w, dx, false);
    benchmark::ClobberMemory();
  }
  set_counters(st, 2.0 * g.macs(), t.seconds());
}

// The kBench cases of tests/cases/conv_cases.h (bench/torch_conv.py times the same list in PyTorch).
struct Case { std::string name; ConvGeom g; };
std::vector<Case> cases() {
  std::vector<Case> v;
  namespace cl = mondi::cases;
  for (const cl::ConvCase& c : cl::conv_cases(cl::kBench)) v.push_back({c.name, cl::geom_of(c)});
  return v;
}

}  // namespace

int main(int argc, char** argv) {
  const Peak p1 = measure_peak(1), p2 = measure_peak(2);
  g_core_peak = std::max(p1.per_core, p2.per_core);
  std::printf("FP32 FMA peak (%d-wide %s, %d chains/thread): per core %.1f GFLOP/s (1 thread %.1f, 2 threads "
              "%.1f per CPU-second); wall clock: 1 thread %.1f, 2 threads %.1f GFLOP/s\n",
              int(vfloat::size), xsimd::default_arch::name(), kChains, g_core_peak / 1e9, p1.per_core / 1e9,
              p2.per_core / 1e9, p1.wall / 1e9, p2.wall / 1e9);
  std::printf("kernels run on %d OpenMP threads; GFLOPS/pct_peak are per CPU-second (process CPU time)\n",
              omp_get_max_threads());
  std::fflush(stdout);
  benchmark::RegisterBenchmark("fma_peak/threads:1", BM_fma_peak)->Arg(1)->MeasureProcessCPUTime();
  benchmark::RegisterBenchmark("fma_peak/threads:2", BM_fma_peak)->Arg(2)->MeasureProcessCPUTime();
  for (const mondi::cases::GemmCase& c : mondi::cases::gemm_cases(mondi::cases::kGemmBench)) {
    const int m = c.M, n = c.N, k = c.K;
    benchmark::RegisterBenchmark(("sgemm/" + std::to_string(m) + "x" + std::to_string(n) + "x" + std::to_string(k)).c_str(),
                                 BM_sgemm)
        ->Args({m, n, k})
        ->MeasureProcessCPUTime()
        ->Unit(benchmark::kMillisecond);
  }
  const char* pass_name[4] = {"fwd", "bwd_data", "bwd_weights", "bwd_data_fresh"};
  for (const Case& c : cases())
    for (int p = 0; p < 4; ++p)
      benchmark::RegisterBenchmark((std::string(pass_name[p]) + "/" + c.name).c_str(),
                                   [g = c.g, p](benchmark::State& st) { run_conv(st, g, Pass(p)); })
          ->MeasureProcessCPUTime()
          ->Unit(benchmark::kMillisecond);
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
}
